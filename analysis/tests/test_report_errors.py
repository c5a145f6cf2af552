"""dmpcsim report's refusals and failures: one line `dmpcsim report: error: ...`, exit 2
for bad input or usage (1 for a failure while writing), and nothing written (no
half-written report directory, an existing one left as it was). Logs made with the
built dmpcsim (the DMPCSIM environment variable, set by ctest; else build/app/dmpcsim)."""
import errno
import os
import pathlib
import sqlite3
import subprocess
import sys

import pytest

ROOT = pathlib.Path(os.environ.get("DMPC_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(ROOT / "analysis"))

import report as report_py  # noqa: E402
from dmpc_analysis import replay, run_plots  # noqa: E402
from log_copies import copy_with  # noqa: E402

DMPCSIM = os.environ.get("DMPCSIM", str(ROOT / "build" / "app" / "dmpcsim"))
REPORT_FILES = {f"{n}.{e}" for n, _, _ in run_plots.FIGURES for e in ("png", "svg")} | {"index.html", "replay.html"}


def report(*args, env=None, cwd=None):
    e = {k: v for k, v in os.environ.items() if not k.startswith("DMPC_REPLAY_")}
    e.update(env or {})
    return subprocess.run([DMPCSIM, "report", *map(str, args)], capture_output=True, text=True, env=e, cwd=cwd)


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("logs")
    out = {}
    for level in ("full", "states"):
        out[level] = d / f"{level}.sqlite"
        r = subprocess.run([DMPCSIM, "run", ROOT / "scenarios" / "paper_loss10.textproto", "--set", "duration_s=3",
                            "--quiet", "--db", out[level], "--db-level", level], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
    return out


def snapshot(d):
    """Every path under d (relative, with hidden ones) and its bytes."""
    return {str(p.relative_to(d)): (p.read_bytes() if p.is_file() else None) for p in sorted(d.rglob("*"))}


def assert_refused(r, status=2, starts=None):
    """One line on stderr, `dmpcsim report: error: ...`, no traceback, nothing on stdout."""
    assert r.returncode == status, (r.returncode, r.stdout, r.stderr)
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("dmpcsim report: error: " + (starts or "")), r.stderr
    assert "Traceback" not in r.stderr and r.stdout == ""
    return lines[0]


# ---- 1. a refusal writes nothing, and names the real knob ----------------------------

def test_a_refused_detail_replay_writes_nothing_and_names_the_environment_variable(logs, tmp_path):
    out = tmp_path / "rd"
    r = report(logs["states"], "-o", out, env={"DMPC_REPLAY_MODE": "detail"})
    line = assert_refused(r, starts=f"{logs['states']}: ")
    assert "needs a log of level 'full'" in line and "level 'states'" in line
    assert "DMPC_REPLAY_MODE=detail" in line and "--replay-mode" not in line  # dmpcsim report has no such option
    assert not out.exists() and sorted(os.listdir(tmp_path)) == []


def test_a_refusal_leaves_an_existing_report_directory_as_it_was(logs, tmp_path):
    out = tmp_path / "old"
    out.mkdir()
    (out / "index.html").write_text("an older report\n")
    (out / "mine.txt").write_text("not the report's\n")
    before = snapshot(out)
    r = report(logs["states"], "-o", out, env={"DMPC_REPLAY_MODE": "detail"})
    assert_refused(r)
    assert snapshot(out) == before


@pytest.mark.parametrize("existing", [False, True])
def test_a_failure_while_writing_leaves_no_half_written_report(logs, tmp_path, monkeypatch, capsys, existing):
    """replay.html fails (the disk is full) after every figure is written: the figures
    must not be left behind, nor the directories created for them."""
    out = tmp_path / "a" / "b" / "report"
    if existing:
        out.mkdir(parents=True)
        (out / "index.html").write_text("an older report\n")
    before = snapshot(tmp_path)

    def full(*a, **k):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    monkeypatch.setattr(replay, "write_replay", full)
    for var in ("DMPC_REPLAY_MODE", "DMPC_REPLAY_BUDGET_MB"):
        monkeypatch.delenv(var, raising=False)
    assert report_py.main([str(logs["full"]), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"dmpcsim report: error: {out}: cannot write the report") and "No space left" in err
    assert snapshot(tmp_path) == before


def test_a_report_into_an_existing_directory_replaces_its_files_and_keeps_the_others(logs, tmp_path):
    out = tmp_path / "rep"
    out.mkdir()
    (out / "index.html").write_text("an older report\n")
    (out / "mine.txt").write_text("not the report's\n")
    r = report(logs["states"], "-o", out)
    assert r.returncode == 0, r.stderr
    assert set(os.listdir(out)) == REPORT_FILES | {"mine.txt"}, "no temporary directory left"
    assert (out / "mine.txt").read_text() == "not the report's\n"
    assert "dmpcsim run report" in (out / "index.html").read_text()
    assert sorted(os.listdir(tmp_path)) == ["rep"]


def test_a_new_report_directory_gets_the_usual_permissions(logs, tmp_path):
    out = tmp_path / "x" / "new"
    r = report(logs["states"], "-o", out, env={"DMPC_REPLAY_MODE": "aggregated"})
    assert r.returncode == 0, r.stderr
    assert set(os.listdir(out)) == REPORT_FILES and sorted(os.listdir(tmp_path / "x")) == ["new"]
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o777 & ~umask


# ---- 2. the environment variables are checked ----------------------------------------

@pytest.mark.parametrize("var,value,valid", [
    ("DMPC_REPLAY_MODE", "bogus", "auto, detail or aggregated"),
    ("DMPC_REPLAY_MODE", "Detail", "auto, detail or aggregated"),
    ("DMPC_REPLAY_BUDGET_MB", "-1", "a number above 0"),
    ("DMPC_REPLAY_BUDGET_MB", "0", "a number above 0"),
    ("DMPC_REPLAY_BUDGET_MB", "abc", "a number above 0"),
    ("DMPC_REPLAY_BUDGET_MB", "nan", "a number above 0"),
    ("DMPC_REPLAY_BUDGET_MB", "inf", "a number above 0"),
])
def test_a_bad_replay_variable_is_refused_naming_it_and_the_valid_values(logs, tmp_path, var, value, valid):
    out = tmp_path / "x"
    line = assert_refused(report(logs["full"], "-o", out, env={var: value}), starts=f"{var}: '{value}'")
    assert valid in line
    assert not out.exists()


def test_valid_replay_variables_choose_the_mode_and_the_budget(logs, tmp_path):
    r = report(logs["full"], "-o", tmp_path / "a", env={"DMPC_REPLAY_MODE": "aggregated"})
    assert r.returncode == 0 and "aggregated mode" in r.stdout, r.stderr
    r = report(logs["full"], "-o", tmp_path / "b", env={"DMPC_REPLAY_BUDGET_MB": "0.001"})
    assert r.returncode == 0 and "aggregated mode" in r.stdout, r.stderr  # above any budget that small


def test_report_py_refuses_a_bad_budget_option(logs, tmp_path):
    r = subprocess.run([sys.executable, ROOT / "analysis" / "report.py", logs["full"], "-o", tmp_path / "x",
                        "--replay-budget-mb", "-1"], capture_output=True, text=True)
    assert r.returncode == 2 and "--replay-budget-mb" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "x").exists()


# ---- 3. errors, not tracebacks --------------------------------------------------------

def test_an_output_path_that_is_a_file_is_refused(logs, tmp_path):
    f = tmp_path / "afile"
    f.write_text("x\n")
    line = assert_refused(report(logs["full"], "-o", "afile", cwd=tmp_path), starts="afile: ")
    assert "not a directory" in line
    assert_refused(report(logs["full"], "-o", "afile/sub", cwd=tmp_path), starts="afile/sub: ")
    assert f.read_text() == "x\n" and sorted(os.listdir(tmp_path)) == ["afile"]


def test_a_log_of_another_schema_version_is_refused_naming_the_file_and_the_versions(logs, tmp_path):
    copy_with(logs["full"], tmp_path / "old.sqlite", "UPDATE run SET schema_version = 3")
    line = assert_refused(report("old.sqlite", "-o", "ro", cwd=tmp_path), starts="old.sqlite: ")
    assert f"schema version 3, this analysis reads version {run_plots.SCHEMA_VERSION}" in line
    assert not (tmp_path / "ro").exists()


def test_inputs_that_are_not_logs_are_refused_with_the_error_prefix(tmp_path):
    (tmp_path / "text.sqlite").write_text("not a database\n")
    sqlite3.connect(tmp_path / "other.sqlite").execute("CREATE TABLE t (x)")
    (tmp_path / "sweep").mkdir()
    for path, what in [("text.sqlite", "not an SQLite file"), ("other.sqlite", "neither a dmpcsim event log"),
                       ("sweep", "no such file")]:
        line = assert_refused(report(path, "-o", "o", cwd=tmp_path))
        assert what in line and path in line, line
        assert not (tmp_path / "o").exists()


# ---- review mends: odd file names, a directory where a report file goes ----------------

@pytest.mark.parametrize("name", ["run#1.sqlite", "run%41.sqlite", "run ?x.sqlite"])
def test_a_log_whose_name_has_uri_characters_is_read_as_that_file(logs, tmp_path, name):
    # The read-only URI is percent-encoded: '#' and '?' no longer cut the path, '%' no longer escapes.
    log = tmp_path / name
    log.write_bytes(logs["full"].read_bytes())
    r = report(log, "-o", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "out" / "index.html").is_file()


def test_a_directory_where_a_report_file_goes_is_refused_and_nothing_is_replaced(logs, tmp_path):
    out = tmp_path / "f"
    (out / "index.html").mkdir(parents=True)
    (out / "index.html" / "x").write_text("mine")
    (out / "comm_graph.png").write_bytes(b"old")
    before = snapshot(out)
    line = assert_refused(report(logs["full"], "-o", out))
    assert "index.html: is a directory" in line
    assert snapshot(out) == before, "no file of the report was moved in"


def test_an_output_path_through_a_directory_not_there_yet_and_back_is_the_directory_it_names(logs, tmp_path):
    r = report(logs["full"], "-o", "newA/../repB", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "repB" / "index.html").is_file()
    assert not (tmp_path / "newA").exists(), "nothing else is created"
