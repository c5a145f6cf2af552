"""Property test of every entry point: bad types, None, huge and non-finite values, embedded
NULs, hostile objects. Each call either succeeds or raises an ordinary Python exception
(TypeError, ValueError incl. ScenarioError, OverflowError, OSError); nothing may crash the
interpreter, raise SystemError (a misused C API) or leave a Scenario changed by a failed
set(). Seeded: the same inputs on every run."""
import math
import os
import random

import pytest

import dmpcsim
from conftest import SOURCE

OK_ERRORS = (TypeError, ValueError, OverflowError, OSError)


class BadIndex:
    def __index__(self):
        raise RuntimeError("no index")  # an exception from inside a conversion


class BadFloat:
    def __float__(self):
        raise ArithmeticError("no float")


class NanFloat:
    def __float__(self):
        return math.nan


class BadPath:
    def __fspath__(self):
        raise OSError("no path")


class WeirdPath:
    def __fspath__(self):
        return 42


class CallbackError(Exception):
    pass


def raising_callback(t, T):
    raise CallbackError("from the callback")


class Str(str):
    pass


class Int(int):
    pass


def hostile():
    return [None, True, False, 0, -1, 1, 7, 2**31, 2**63 - 1, 2**63, 2**64, -(2**63) - 1, 10**400, 0.5, -0.0,
            math.nan, math.inf, -math.inf, 1e308, 5e-324, "", "\0", "x\0y", "é", "\udcff", "a" * 100_000, "{", "[0]", "=",
            b"bytes", b"\xff", bytearray(b"x"), [], [1], {}, {"a": 1}, (), object(), lambda *a: 0, Ellipsis, 1 + 2j,
            BadIndex(), BadFloat(), NanFloat(), BadPath(), WeirdPath(), Str("admm.n_max"), Int(3), memoryview(b"x"),
            float, dmpcsim, os.devnull, "/", "/proc/self/mem", "/nonexistent/x"]


def call(f, *args, **kw):
    """f(*args, **kw): the result, or the ordinary exception it raised."""
    try:
        return f(*args, **kw)
    except OK_ERRORS as e:
        assert not isinstance(e, SystemError)
        return e
    except (RuntimeError, ArithmeticError, CallbackError) as e:  # only our hostile objects' own exceptions
        assert str(e) in ("no index", "no float", "from the callback"), repr(e)
        return e


@pytest.fixture(scope="module")
def small():
    return dmpcsim.Scenario.load(os.path.join(SOURCE, "scenarios", "paper.textproto")).set("duration_s", 0.2)


def test_scenario_constructors_take_any_argument(tmp_path):
    for v in hostile():
        for allow in (False, v):
            call(dmpcsim.Scenario.load, v, allow_large=allow)
            call(dmpcsim.Scenario.from_text, v, allow_large=allow)
            call(dmpcsim.Scenario.from_text, 'name: "x"', name=v)
    call(dmpcsim.Scenario.load, tmp_path)  # a directory
    with pytest.raises(dmpcsim.ScenarioError, match="larger than"):
        dmpcsim.Scenario.from_text("#" * (17 << 20))


FIELDS = ["name", "seed", "duration_s", "admm.n_max", "robots.count", "robots.radius_m", "robots.line_step.y",
          "curve.name", "curve.params.a", "curve.params", "network.range_m", "network.loss", "network.loss.model",
          "network.loss.p", "network.latency.base_s", "network.channel.mac", "timing.dt_s", "timing.beacon_window_s",
          "faults[0].t_s", "faults[0]", "faults", "faults[1].kind", "controller.eta3", "solver.backend", "live",
          "admm", "admm.n_max.x", "admm..n_max", ".admm", "admm.", "robots[0]", "x[99999999999]", "faults[-1]",
          "faults[0x1]", "network.loss.p=0.1", "a" * 5000, "curve.params.a.b"]
VALUES = [0, 1, 3, -1, 2**32, 2**64, 10**30, 0.1, 1e-9, 1e300, -1e300, math.nan, math.inf, "bernoulli", "dcf", '"quartic"',
          "{model: \"bernoulli\" p: 0.1}", "{", "}", "{t_s: 1 kind: \"node_crash\" a: 1}", "true", True, None, "", "\0",
          "'", '"', "\\", "é", "x" * 10_000]


def test_random_sets_succeed_or_raise_and_a_failed_one_changes_nothing(small):
    rnd = random.Random(2026)
    sc = small.copy()
    ok = 0
    for _ in range(2000):
        before, sets = sc.text(), sc.sets
        if rnd.random() < 0.15:
            arg = {rnd.choice(FIELDS): rnd.choice(VALUES + hostile()) for _ in range(rnd.randint(0, 3))}
            r = call(sc.set, arg)
        else:
            r = call(sc.set, rnd.choice(FIELDS + hostile()[:20]), rnd.choice(VALUES + hostile()))
        if isinstance(r, BaseException):
            assert (sc.text(), sc.sets) == (before, sets), r
        else:
            ok += 1
            # The effective text loads back to itself.
            assert dmpcsim.Scenario.from_text(sc.text()).text() == sc.text()
        if rnd.random() < 0.05:
            sc = small.copy()
    assert ok > 100  # the property was checked on many accepted scenarios, not only on errors


def test_run_takes_any_argument(tmp_path, small, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a relative db (a hostile string) is written there
    rnd = random.Random(7)
    notes = tmp_path / "notes.txt"
    notes.write_text("keep")
    good = {"scenario": small, "seed": 3, "db": None, "db_level": "full", "threads": 1, "progress": False}
    pools = {
        "scenario": hostile() + [small, os.path.join(SOURCE, "scenarios", "paper.textproto"), b"\xff.sqlite", "\udcff"],
        "seed": hostile(),
        "db": hostile() + [tmp_path / "r.sqlite", notes, tmp_path, tmp_path / "no" / "r.sqlite", "/dev/null", b"\xff.sqlite"],
        "db_level": hostile() + ["full", "states", "summary", "FULL"],
        "threads": hostile() + [2, 256, 257],
        "progress": hostile() + [lambda t, T: None, lambda: None, raising_callback],
    }
    runs = 0
    for i in range(400):
        args = dict(good)
        for k in rnd.sample(sorted(pools), rnd.randint(1, 2)):
            args[k] = rnd.choice(pools[k])
        if args["scenario"] is not small and isinstance(args["scenario"], str) and args["scenario"].endswith("paper.textproto"):
            args["scenario"] = small  # keep every run short
        r = call(dmpcsim.run, args.pop("scenario"), **args)
        if isinstance(r, dmpcsim.Result):
            runs += 1
            assert len(r.fingerprint) == 16 and repr(r) and (r.log is None or os.path.exists(r.log))
        elif isinstance(r, dmpcsim.ScenarioError):
            assert str(r) and repr(r) and (r.file is None or isinstance(r.file, str))
    assert notes.read_text() == "keep"
    assert runs > 20


def test_mutated_scenario_texts_load_or_raise_scenario_error():
    text = open(os.path.join(SOURCE, "scenarios", "paper_loss10.textproto")).read()
    rnd = random.Random(11)
    loaded = ran = 0
    for _ in range(600):
        t = list(text)
        for _ in range(rnd.randint(1, 4)):
            i = rnd.randrange(len(t))
            op = rnd.random()
            if op < 0.4:
                t[i] = rnd.choice("{}[]:\"'\\0123456789.-e \n\0xé")
            elif op < 0.7:
                del t[i:i + rnd.randint(1, 20)]
            else:
                t.insert(i, rnd.choice(["9" * 30, "{", "}", "nan", "inf", "-", "robots {", "\"", "1e400"]))
        try:
            sc = dmpcsim.Scenario.from_text("".join(t), name="mutant")
        except dmpcsim.ScenarioError as e:
            assert str(e).startswith("mutant")
            continue
        loaded += 1
        if ran < 30 and not isinstance(call(sc.set, "duration_s", 0.2), BaseException):
            ran += 1
            assert len(dmpcsim.run(sc).fingerprint) == 16
    assert loaded > 10


def test_sweep_takes_any_argument(tmp_path, small, monkeypatch):
    monkeypatch.chdir(tmp_path)
    os.environ.pop("DMPCSIM_EXE", None)
    for v in hostile():
        for kw in ({"jobs": v}, {"threads": v}, {"set": v}, {"table": v}, {"out": v}):
            args = {"out": tmp_path / "o", "jobs": 1}
            args.update(kw)
            r = call(dmpcsim.sweep, v if "out" in kw else tmp_path / "nothing.textproto", **args)
            assert isinstance(r, BaseException)
