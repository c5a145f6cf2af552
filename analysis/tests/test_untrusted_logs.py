"""Logs from elsewhere (issue #30): report.py treats every file it reads as untrusted. A
path that is not a regular file, a file that is not a dmpcsim log, a log with a bad value
in any table, a damaged sweep directory: one line `dmpcsim report: error: ...` on stderr,
exit 2, no traceback, no hang, nothing written (docs/RELIABILITY.md, "Reading logs you did
not write"). Logs made with the built dmpcsim (DMPCSIM, set by ctest; else build/app/dmpcsim)."""
import os
import pathlib
import shutil
import signal
import sqlite3
import stat
import subprocess
import sys
import tempfile
import time

import pytest

ROOT = pathlib.Path(os.environ.get("DMPC_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(ROOT / "analysis"))

from dmpc_analysis import logfile  # noqa: E402
from log_copies import copy_with, damaged_copy  # noqa: E402

DMPCSIM = os.environ.get("DMPCSIM", str(ROOT / "build" / "app" / "dmpcsim"))
REPORT = ROOT / "analysis" / "report.py"


def report(path, out, timeout=60, env=None, **kw):
    """report.py (this tree's, as `dmpcsim report` runs it) on path."""
    e = {k: v for k, v in os.environ.items() if not k.startswith("DMPC_REPLAY_")}
    e.update(env or {})
    return subprocess.run([e.get("DMPC_PYTHON", sys.executable), str(REPORT), "-o", str(out), "--", str(path)],
                          capture_output=True, text=True, timeout=timeout, env=e, **kw)


def refused(r, *words):
    """One line, `dmpcsim report: error: ...`, exit 2, no traceback; the line has `words`."""
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr[-3000:])
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("dmpcsim report: error: "), r.stderr[-3000:]
    assert "Traceback" not in r.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    d = tmp_path_factory.mktemp("untrusted")
    p = d / "run.sqlite"
    r = subprocess.run([DMPCSIM, "run", str(ROOT / "scenarios" / "paper_loss10.textproto"), "--set", "duration_s=1",
                        "--quiet", "--db", str(p)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return p


# ---- 1. the path: refused before it is opened ----------------------------------------

def test_a_fifo_is_refused_before_it_is_opened(tmp_path):
    fifo = tmp_path / "run.sqlite"
    os.mkfifo(fifo)
    t0 = time.monotonic()
    refused(report(fifo, tmp_path / "out", timeout=20), str(fifo), "a FIFO")  # opening it would block
    assert time.monotonic() - t0 < 15 and not (tmp_path / "out").exists()


def test_a_device_and_a_directory_named_as_the_log_are_refused(tmp_path):
    refused(report("/dev/null", tmp_path / "out"), "/dev/null", "a character device")
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "results.sqlite").mkdir()  # a sweep directory whose results are a directory
    refused(report(tmp_path / "d", tmp_path / "out"), "results.sqlite", "a directory")


def test_a_symbolic_link_loop_is_named(tmp_path):
    a, b = tmp_path / "a.sqlite", tmp_path / "b.sqlite"
    a.symlink_to(b)
    b.symlink_to(a)
    refused(report(a, tmp_path / "out"), str(a), "loop of symbolic links")


def test_an_unreadable_log_says_permission_denied_not_empty(log):
    d = pathlib.Path(tempfile.mkdtemp(prefix="dmpc-perm-"))
    try:
        os.chmod(d, 0o755)  # reachable by the unprivileged user below
        p = d / "run.sqlite"
        shutil.copy(log, p)
        os.chmod(p, 0)
        # root reads any file: the check then runs as nobody, who cannot
        kw = {"user": "nobody"} if os.geteuid() == 0 else {}
        r = report(p, d / "out", env={"MPLCONFIGDIR": str(d)}, **kw)
        line = refused(r, str(p), "permission denied")
        assert "empty" not in line
    finally:
        shutil.rmtree(d)


def test_an_empty_file_and_another_applications_database_are_refused(tmp_path):
    (tmp_path / "e.sqlite").write_bytes(b"")
    refused(report(tmp_path / "e.sqlite", tmp_path / "out"), "is empty")
    other = sqlite3.connect(tmp_path / "o.sqlite")
    other.execute("PRAGMA application_id = 1234")
    other.execute("CREATE TABLE run (x)")
    other.execute("CREATE TABLE records (x)")
    other.commit()
    other.close()
    refused(report(tmp_path / "o.sqlite", tmp_path / "out"), "another application", "1234")


# ---- 2. every value read is validated ------------------------------------------------

@pytest.mark.parametrize("sql,words", [
    ("UPDATE states SET x_m = 'abc' WHERE event_seq = (SELECT min(event_seq) FROM states)",
     ["table states, column x_m, row event_seq = ", "'abc'"]),
    ("UPDATE states SET x_m = NULL WHERE event_seq = (SELECT max(event_seq) FROM states)",
     ["table states, column x_m", "NULL"]),
    ("UPDATE states SET robot = 99 WHERE event_seq = (SELECT min(event_seq) FROM states)",
     ["table states, column robot", "99", "not a robot"]),
    ("UPDATE admm SET iteration = 1000000000 WHERE event_seq = (SELECT min(event_seq) FROM admm)",
     ["table admm, column iteration"]),
    ("UPDATE run SET summary_json = '{not json'", ["table run, column summary_json, row id = 1", "not JSON"]),
    ("UPDATE run SET summary_json = '{\"messages\": {\"sent\": \"many\"}}'", ["summary_json", "messages.sent"]),
    ("DELETE FROM run", ["table run: no run row"]),
    ("DELETE FROM robots", ["table robots is empty"]),
    ("DELETE FROM robots WHERE robot = 7", ["field robots is 8", "robots table has 7 robots"]),
    ("UPDATE run SET db_level = 'everything'", ["table run, column db_level, row id = 1", "'everything'"]),
    ("UPDATE run SET status = 'exploded'", ["table run, column status", "'exploded'"]),
    ("UPDATE run SET schema_version = 'five'", ["schema version 'five'"]),
    ("UPDATE broadcasts SET decisions = '[[0, 99]]' WHERE event_seq = (SELECT min(event_seq) FROM broadcasts)",
     ["table broadcasts, column decisions, row event_seq = "]),
    ("UPDATE broadcasts SET decisions = 'not json' WHERE event_seq = (SELECT min(event_seq) FROM broadcasts)",
     ["table broadcasts, column decisions"]),
    ("UPDATE records SET a = -5 WHERE kind = 'cycle.begin'", ["table records, column a"]),
    ("UPDATE records SET robot = 4000 WHERE seq = (SELECT min(seq) FROM records)", ["table records, column robot"]),
    ("UPDATE field_grid SET phi = 'x' WHERE ix = 3 AND iy = 4", ["table field_grid, column phi, row ix || ',' || iy = 3,4"]),
    ("DROP TABLE admm", ["has no table admm"]),
    ("DROP VIEW events; DROP VIEW trajectories; ALTER TABLE states DROP COLUMN phi", ["table states has no column phi"]),
])
def test_a_bad_value_is_named_by_table_column_and_row(log, tmp_path, sql, words):
    bad = damaged_copy(log, tmp_path / "bad.sqlite", sql.split("; "))
    refused(report(bad, tmp_path / "out"), str(bad), *words)
    assert not (tmp_path / "out").exists()


def test_the_logs_own_views_are_never_read(log, tmp_path):
    """A replaced view (here: an endless recursive one) is shadowed by the analysis's own
    TEMP views of eventlog/schema.sql: reading it gives the unchanged log's rows, at once.
    (test_damaged_logs.py runs the whole report on such a log.)"""
    bad = damaged_copy(log, tmp_path / "v.sqlite", [
        "DROP VIEW trajectories",
        "CREATE VIEW trajectories AS WITH RECURSIVE r(t_s) AS (SELECT 0 UNION ALL SELECT t_s + 1 FROM r) "
        "SELECT t_s, 0 AS robot, 0 AS x_m, 0 AS y_m, 0 AS theta1_m_s, 0 AS theta2_m_s, 0 AS phi FROM r"])
    t0 = time.monotonic()
    conn = logfile.open_log(bad)
    n = conn.execute("SELECT count(*) FROM trajectories").fetchone()[0]
    assert n == sqlite3.connect(log).execute("SELECT count(*) FROM states").fetchone()[0]
    assert time.monotonic() - t0 < 10
    assert "RECURSIVE" in sqlite3.connect(bad).execute(
        "SELECT sql FROM sqlite_master WHERE name = 'trajectories'").fetchone()[0]  # the log's own is still there


def test_a_query_that_runs_too_long_is_stopped(log, tmp_path, monkeypatch):
    monkeypatch.setattr(logfile, "PROGRESS_STEP", 1000)
    conn = logfile.open_log(log)
    conn._budget.limit = 10 ** 6
    with pytest.raises(logfile.LogError, match="bounded work"):
        conn.execute("WITH RECURSIVE r(x) AS (SELECT 0 UNION ALL SELECT x + 1 FROM r) SELECT count(*) FROM r").fetchone()


def test_sigterm_ends_a_long_read_within_a_second_with_130(log, tmp_path):
    """A statement that would run for minutes: SIGTERM ends the process within 1 s, exit 130."""
    code = (f"import sys; sys.path.insert(0, {str(ROOT / 'analysis')!r}); import report; from dmpc_analysis import logfile\n"
            "logfile.install_signal_handlers()\n"
            "def run():\n"
            f"    c = logfile.open_log({str(log)!r}); c._budget.limit = 10 ** 15\n"
            "    print('ready', flush=True)\n"
            "    c.execute('WITH RECURSIVE r(x) AS (SELECT 0 UNION ALL SELECT x + 1 FROM r) SELECT count(*) FROM r').fetchone()\n"
            "try:\n    run()\nexcept logfile.Interrupted:\n"
            "    print('dmpcsim report: error: interrupted', file=sys.stderr); sys.exit(130)\n")
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "ready"
    time.sleep(0.3)
    t0 = time.monotonic()
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=10)
    assert time.monotonic() - t0 < 1.0 and p.returncode == 130, err
    assert "Traceback" not in err


# ---- 3. names clipped for figures ----------------------------------------------------

def test_a_huge_scenario_name_is_clipped_in_the_report(log, tmp_path):
    name = "n" * 200_000
    bad = damaged_copy(log, tmp_path / "name.sqlite", [f"UPDATE run SET scenario_name = '{name}'"])
    r = report(bad, tmp_path / "out", timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    for f in ("index.html", "theta.svg", "replay.html"):
        text = (tmp_path / "out" / f).read_text()
        assert "n" * 100 not in text, f  # clipped wherever it is shown
        assert "n" * 40 in text, f


# ---- 4. a damaged sweep directory ----------------------------------------------------

@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    d = tmp_path_factory.mktemp("usweep")
    f = d / "s.textproto"
    f.write_text(f'name: "u"\nbase: "{ROOT / "scenarios" / "paper.textproto"}"\nset: "duration_s=1"\n'
                 'axes { field: "admm.n_max" values: ["1", "2"] name: "n_max" }\nseeds: 1\n')
    r = subprocess.run([DMPCSIM, "sweep", str(f), "-j", "1", "--out", str(d / "out"), "--quiet"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return d / "out"


@pytest.mark.parametrize("name,damage,words", [
    ("results.sqlite", lambda p: p.write_bytes(p.read_bytes()[:3000]), ["results.sqlite"]),
    ("results.sqlite", lambda p: p.write_bytes(b"x" * 5000), ["results.sqlite", "not an SQLite file"]),
    ("results.csv", lambda p: p.write_bytes(p.read_bytes()[:-40]), ["results.csv", "fields"]),
    ("results.csv", lambda p: p.write_bytes(b"\xff\xfe" + p.read_bytes()), ["results.csv", "UTF-8"]),
    ("sweep.textproto", lambda p: p.write_bytes(p.read_bytes()[:10] + b"\0\0\0"), ["sweep.textproto", "NUL"]),
])
def test_a_damaged_sweep_directory_names_the_file(sweep, tmp_path, name, damage, words):
    d = tmp_path / "copy"
    shutil.copytree(sweep, d)
    damage(d / name)
    refused(report(d, tmp_path / "out"), str(d / name), *words)
    assert not (tmp_path / "out").exists()


def test_an_intact_sweep_directory_is_reported(sweep, tmp_path):
    r = report(sweep, tmp_path / "out")
    assert r.returncode == 0, r.stderr
