"""A property of report.py on logs from elsewhere (issue #30): for many damaged copies of
one small valid log (bytes flipped in its pages, truncated, a value of every column of
every table replaced by NULL, text or a huge number, tables dropped, views replaced, one
by an endless recursive view), the report either succeeds (0) or refuses with one line
(2): never a traceback, never a hang, and nothing is written outside its output
directory. The cases are drawn with a fixed seed, so that a failure reproduces."""
import contextlib
import io
import os
import pathlib
import random
import resource
import sqlite3
import subprocess
import sys
import time

import pytest

ROOT = pathlib.Path(os.environ.get("DMPC_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(ROOT / "analysis"))

import report as report_py  # noqa: E402
from dmpc_analysis import logfile  # noqa: E402
from log_copies import damage, damaged_copy  # noqa: E402

DMPCSIM = os.environ.get("DMPCSIM", str(ROOT / "build" / "app" / "dmpcsim"))
VALUES = ["NULL", "'text'", "9e999", str(2 ** 62), "-1", "x'00ff'"]  # 9e999: an infinity


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    d = tmp_path_factory.mktemp("damaged")
    p = d / "run.sqlite"
    r = subprocess.run([DMPCSIM, "run", str(ROOT / "scenarios" / "paper_loss10.textproto"), "--set", "duration_s=1",
                        "--quiet", "--db", str(p)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return p


def value_cases(log):
    """(name, statements): a value of each column of each table (of its first row)
    replaced by one of VALUES, drawn with a fixed seed."""
    rng = random.Random(30)
    keys = {"field_grid": "ix = 0 AND iy = 0", "admm": "event_seq = (SELECT min(event_seq) FROM admm)"}
    out = []
    for table, cols in logfile.schema()[1].items():
        where = keys.get(table, f"rowid = (SELECT min(rowid) FROM {table})")
        for col, _, _ in cols:
            v = rng.choice(VALUES)
            out.append((f"{table}.{col}={v}", [f"UPDATE {table} SET {col} = {v} WHERE {where}"]))
    return out


def structure_cases():
    out = [(f"drop {t}", [f"DROP TABLE {t}"]) for t in ("run", "robots", "fates", "message_kinds", "records", "states")]
    out.append(("states as a view", ["ALTER TABLE states RENAME TO s2", "CREATE VIEW states AS SELECT * FROM s2"]))
    out.append(("messages replaced", ["DROP VIEW messages", "CREATE VIEW messages AS SELECT 1 AS x"]))
    out.append(("fate names", ["UPDATE fates SET name = 'x' || fate"]))
    out.append(("a huge summary", ["UPDATE run SET summary_json = '[' || replace(hex(zeroblob(100000)), '00', '1,') || '1]'"]))
    out.append(("a deep summary", ["UPDATE run SET summary_json = replace(hex(zeroblob(5000)), '00', '[') "]))
    return out


def byte_cases(log):
    """Copies with bytes flipped in random pages, and truncated ones."""
    rng = random.Random(29)
    size = log.stat().st_size
    out = []
    for k in range(14):
        flips = [(rng.randrange(100, size), rng.randrange(1, 256)) for _ in range(rng.choice([1, 8, 64]))]
        out.append((f"flip{k}", flips, None))
    for frac in (0.1, 0.5, 0.9, 0.999):
        out.append((f"truncate{frac}", [], int(size * frac)))
    return out


def snapshot(d, skip):
    return {str(p.relative_to(d)): p.stat().st_size if p.is_file() else None
            for p in sorted(d.rglob("*")) if skip not in p.parents and p != skip}


def run_report(path, out):
    """report.py's main in this process (no interpreter start per case): status, stderr."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        status = report_py.main(["-o", str(out), "--", str(path)], env={})
    return status, err.getvalue()


def check(path, tmp_path, name):
    out = tmp_path / "out"
    before = snapshot(tmp_path, out)
    status, err = run_report(path, out)
    assert status in (0, 2), (name, status, err)
    assert "Traceback" not in err, (name, err)
    if status == 2:
        assert len(err.splitlines()) == 1 and err.startswith("dmpcsim report: error: "), (name, err)
    assert snapshot(tmp_path, out) == before, f"{name}: wrote outside the output directory"
    return status


def test_damaged_copies_give_a_report_or_one_line(log, tmp_path, monkeypatch):
    # The figures are drawn (their data read and plotted) but saved as small PNGs only:
    # the property is about reading the log, and this keeps the test within a minute.
    from dmpc_analysis import db as db_module, run_plots
    def small_png(fig, outdir, name):
        p = outdir / f"{name}.png"
        fig.savefig(p, dpi=20)
        return [p, p]
    monkeypatch.setattr(run_plots, "save_figure", small_png)
    monkeypatch.setattr(db_module, "save_figure", small_png)
    t0 = time.process_time()  # CPU time, not wall time: the machine may be shared
    results = {}
    cases = [(n, s) for n, s in value_cases(log) + structure_cases()]
    for k, (name, statements) in enumerate(cases):
        d = tmp_path / f"v{k}"
        d.mkdir()
        try:
            changed = damage(log, d / "run.sqlite", statements)
        except sqlite3.Error:  # SQLite refuses this edit itself (text in an INTEGER PRIMARY KEY)
            continue
        if changed or not statements[0].startswith("UPDATE"):  # (an UPDATE of an empty table damages nothing)
            results[name] = check(d / "run.sqlite", d, name)
    for name, flips, cut in byte_cases(log):
        d = tmp_path / name
        d.mkdir()
        data = bytearray(log.read_bytes())
        for at, x in flips:
            data[at] ^= x
        bad = d / "run.sqlite"
        bad.write_bytes(bytes(data[:cut] if cut is not None else data))
        results[name] = check(bad, d, name)
    refused = sum(s == 2 for s in results.values())
    # The damage must mostly be found (a NULL in a nullable column, a flipped byte in
    # unused space, is no damage to the report): guards against cases that do nothing.
    assert refused >= 0.6 * len(results), results
    assert results["drop run"] == 2 and results["truncate0.5"] == 2
    assert time.process_time() - t0 < 90


def test_an_endless_recursive_view_ends_promptly(log, tmp_path):
    """Every view the report reads, replaced by an endless one: the report does not read
    them (its own TEMP views shadow them), so it ends, and with the log's data."""
    views = [name for name, _ in logfile.schema()[2]]
    endless = "WITH RECURSIVE r(x) AS (SELECT 0 UNION ALL SELECT x + 1 FROM r) SELECT x FROM r"
    statements = [f"DROP VIEW {v}" for v in reversed(views)]
    statements += [f"CREATE VIEW {v} AS {endless}" for v in views]
    bad = damaged_copy(log, tmp_path / "run.sqlite", statements)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    r = subprocess.run([sys.executable, str(ROOT / "analysis" / "report.py"), "-o", str(tmp_path / "out"), "--",
                        str(bad)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr[-2000:]
    after = resource.getrusage(resource.RUSAGE_CHILDREN)  # CPU time: the machine may be shared
    assert (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime) < 30
