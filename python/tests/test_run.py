"""dmpcsim.run against `dmpcsim run`: the same fingerprint, summary and log."""
import json
import math
import os
import sqlite3

import pytest

import dmpcsim
from conftest import SOURCE, command, command_summary

WALL_CLOCK = {("wall_s",), ("solves", "mean_s"), ("solves", "p99_s"), ("solves", "max_s")}


def like_json(d, j, path=()):
    """Whether the module's summary dict `d` holds what the command's JSON `j` holds (its
    64-bit integers as strings, non-finite numbers as "NaN"/"Infinity"), measured wall-clock
    fields excepted; returns the differences."""
    diffs = []
    if isinstance(j, dict):
        if not isinstance(d, dict) or set(d) != set(j):
            return [(path, sorted(d) if isinstance(d, dict) else d, sorted(j))]
        for k in j:
            if path + (k,) not in WALL_CLOCK:
                diffs += like_json(d[k], j[k], path + (k,))
    elif isinstance(j, list):
        if not isinstance(d, list) or len(d) != len(j):
            return [(path, d, j)]
        for i, (a, b) in enumerate(zip(d, j)):
            diffs += like_json(a, b, path + (i,))
    elif isinstance(d, bool) or isinstance(j, bool):
        if d is not j:
            diffs.append((path, d, j))
    elif isinstance(d, int) and isinstance(j, str):
        if str(d) != j:
            diffs.append((path, d, j))
    elif isinstance(d, float) and not math.isfinite(d):
        if {"NaN": math.isnan(d), "Infinity": d == math.inf, "-Infinity": d == -math.inf}.get(j) is not True:
            diffs.append((path, d, j))
    elif type(d) is not type(j) and not (isinstance(d, float) and isinstance(j, (int, float))):
        diffs.append((path, d, j))
    elif d != j:
        diffs.append((path, d, j))
    return diffs


@pytest.mark.parametrize("name,sets,seed", [
    ("paper", ["duration_s=5"], None),
    ("paper", ["duration_s=5", "admm.n_max=3"], 7),
    ("paper_loss10", ["duration_s=5"], 3),
    ("paper_wifi", ["duration_s=2"], 2),
])
def test_fingerprint_and_summary_are_the_commands(exe, tmp_path, name, sets, seed):
    path = os.path.join(SOURCE, "scenarios", name + ".textproto")
    sc = dmpcsim.Scenario.load(path)
    for s in sets:
        k, v = s.split("=", 1)
        sc.set(k, int(v) if v.isdigit() else v)
    r = dmpcsim.run(sc, seed=seed)
    args = [path] + [a for s in sets for a in ("--set", s)] + (["--seed", str(seed)] if seed is not None else [])
    j = command_summary(exe, tmp_path, *args)
    assert r.fingerprint == j["fingerprint"]
    assert like_json(r.summary, j) == []
    # The command's text summary prints the same fingerprint.
    out = command(exe, "run", *args).stdout
    assert f"fingerprint {r.fingerprint}" in out
    assert r.warnings == j["warnings"]


def test_the_comparison_of_summaries_does_see_a_difference(exe, tmp_path, paper):
    j = command_summary(exe, tmp_path, paper, "--set", "duration_s=3")
    d = dmpcsim.run(dmpcsim.Scenario.load(paper).set("duration_s", 3)).summary
    assert like_json(d, j) == []
    d["events"] += 1
    assert like_json(d, j) != []


def test_a_path_runs_as_its_scenario(paper):
    sc = dmpcsim.Scenario.load(paper).set("duration_s", 2)
    assert dmpcsim.run(paper).fingerprint == dmpcsim.run(dmpcsim.Scenario.load(paper)).fingerprint
    assert dmpcsim.run(sc).fingerprint != dmpcsim.run(paper).fingerprint


def test_seed_and_threads(paper):
    sc = dmpcsim.Scenario.load(os.path.join(SOURCE, "scenarios", "paper_loss10.textproto")).set("duration_s", 3)
    a = dmpcsim.run(sc, seed=5)
    assert sc.seed == 1  # the run's seed does not change the scenario
    assert dmpcsim.run(sc, seed=5, threads=2).fingerprint == a.fingerprint
    assert dmpcsim.run(sc, seed=6).fingerprint != a.fingerprint
    assert a.summary["seed"] == 5


def test_the_log_is_the_commands_and_replay_verifies_it(exe, tmp_path, paper):
    db = tmp_path / "run.sqlite"
    sc = dmpcsim.Scenario.load(paper).set("duration_s", 3)
    r = dmpcsim.run(sc, db=db)
    assert isinstance(r.log, dmpcsim.Log) and r.log.path == str(db) and r.log.status == "finished" and r.log.level == "full"
    assert os.fspath(r.log) == str(db)
    with sqlite3.connect(r.log) as con:
        status, fp, level, origin, summary = con.execute(
            "SELECT status, fingerprint, db_level, origin, summary_json FROM run").fetchone()
    assert (status, fp, level, origin) == ("finished", r.fingerprint, "full", "run")
    assert like_json(r.summary, json.loads(summary)) == []
    # The command re-executes the stored scenario and finds every row the same.
    v = command(exe, "replay", "--verify", str(db), check=False)
    assert v.returncode == 0, v.stdout + v.stderr
    # The command's own log of the same run has the same rows.
    cdb = tmp_path / "cmd.sqlite"
    command(exe, "run", paper, "--set", "duration_s=3", "--db", str(cdb), "--quiet")
    q = "SELECT count(*), total(t_ns), total(robot) FROM events"
    with sqlite3.connect(db) as a, sqlite3.connect(cdb) as b:
        assert a.execute(q).fetchone() == b.execute(q).fetchone()
    # A log is replaced by the next run's.
    dmpcsim.run(sc.set("duration_s", 1), db=db, db_level="summary")
    with sqlite3.connect(db) as con:
        assert con.execute("SELECT db_level, status FROM run").fetchone() == ("summary", "finished")


def test_db_refuses_what_the_command_refuses(tmp_path, paper):
    sc = dmpcsim.Scenario.load(paper).set("duration_s", 1)
    precious = tmp_path / "notes.txt"
    precious.write_text("not a log")
    with pytest.raises(ValueError, match="not replaced|not a dmpcsim log"):
        dmpcsim.run(sc, db=precious)
    assert precious.read_text() == "not a log"
    with pytest.raises(FileNotFoundError):
        dmpcsim.run(sc, db=tmp_path / "missing" / "run.sqlite")
    with pytest.raises(ValueError, match="needs db"):
        dmpcsim.run(sc, db_level="states")
    with pytest.raises(ValueError, match="db_level"):
        dmpcsim.run(sc, db=tmp_path / "x.sqlite", db_level="everything")
    assert not (tmp_path / "x.sqlite").exists()


def test_progress_callback_sees_every_simulated_second_and_its_exception_stops_the_run(tmp_path, paper):
    sc = dmpcsim.Scenario.load(paper).set("duration_s", 4)
    seen = []
    dmpcsim.run(sc, progress=lambda t, T: seen.append((t, T)))
    assert [t for t, _ in seen] == [1, 2, 3, 4] and all(T == 4 for _, T in seen)

    class Stop(Exception):
        pass

    def stop_at_2(t, T):
        if t >= 2:
            raise Stop("enough")

    db = tmp_path / "stopped.sqlite"
    with pytest.raises(Stop, match="enough"):
        dmpcsim.run(sc, db=db, progress=stop_at_2)
    with sqlite3.connect(db) as con:
        assert con.execute("SELECT status FROM run").fetchone() == ("interrupted",)
        assert con.execute("SELECT max(t_ns) FROM events").fetchone()[0] <= 2_000_000_000
