"""dmpcsim from Python: run scenarios in-process, sweep them with the command's process pool.

    import dmpcsim
    sc = dmpcsim.Scenario.load("scenarios/paper.textproto").set("admm.n_max", 3)
    r = dmpcsim.run(sc, seed=7)
    r.summary["min_distance_m"], r.fingerprint

docs/PYTHON.md, "The compiled module". Scenario, run, Result, Log and ScenarioError are
compiled (dmpcsim._core, python/src/); sweep() runs the dmpcsim executable.
"""
import os

from ._core import Log, Result, Scenario, ScenarioError, __version__, git_revision, run

__all__ = ["Log", "Result", "Scenario", "ScenarioError", "run", "sweep", "dmpcsim_executable", "__version__"]

_TABLES = ("runs", "combinations", "aggregates", "pooled")


def dmpcsim_executable():
    """The dmpcsim command that sweep() runs: $DMPCSIM_EXE if set, else the one this module
    was built or installed with, else the first on PATH. FileNotFoundError if none is."""
    env = os.environ.get("DMPCSIM_EXE")
    if env:
        if not (os.path.isfile(env) and os.access(env, os.X_OK)):
            raise FileNotFoundError(f"DMPCSIM_EXE={env}: not an executable file")
        return env
    tried = []
    try:
        from . import _locations
        exe = _locations.DMPCSIM_EXE
        if _locations.RELATIVE:
            exe = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), exe))
        if os.path.isfile(exe) and os.access(exe, os.X_OK):
            return exe
        tried.append(exe)
    except ImportError:
        pass
    import shutil
    exe = shutil.which("dmpcsim")
    if exe:
        return exe
    raise FileNotFoundError("the dmpcsim executable was not found (looked at " + ", ".join(tried + ["PATH"]) +
                            "); set DMPCSIM_EXE to its path")


def _plan_file(plan, base_dir):
    """(path, temporary): a sweep file's path, or sweep text written to a temporary file in
    base_dir (its `base` is relative to the sweep file: to base_dir)."""
    if isinstance(plan, (str, os.PathLike)) and not (isinstance(plan, str) and "\n" in plan):
        path = os.fsdecode(os.fspath(plan))
        if "\0" in path:
            raise ValueError("sweep: embedded null character in the path")
        if not os.path.exists(path):
            raise FileNotFoundError(2, "No such file or directory", path)
        return path, False
    if not isinstance(plan, str):
        raise TypeError(f"sweep: plan_or_path must be a path (str or os.PathLike) or sweep text (str), not {type(plan).__name__}")
    if "\0" in plan:
        raise ValueError("sweep: embedded null character in the sweep text")
    import tempfile
    fd, path = tempfile.mkstemp(prefix=".dmpcsim-sweep-", suffix=".textproto", dir=base_dir or ".")
    with os.fdopen(fd, "w") as f:
        f.write(plan)
    return path, True


def _int(name, v, lo, hi):
    if isinstance(v, bool) or not hasattr(v, "__index__"):
        raise TypeError(f"sweep: {name} must be an int, not {type(v).__name__}")
    v = v.__index__()
    if not lo <= v <= hi:
        raise ValueError(f"sweep: {name} {v} is not in [{lo}, {hi}]")
    return v


def sweep(plan_or_path, jobs=2, out=None, *, set=(), db=False, threads=1, table="runs", progress=False, base_dir=None):
    """Runs a sweep (docs/SWEEPS.md) with `dmpcsim sweep FILE --out OUT -j JOBS`: each run a
    child process, resumable (run it again with the same out: the runs done are kept). Returns
    one table of OUT/results.sqlite as a pandas DataFrame: `table` runs (a row per run: axis
    values, seed, status, fingerprint, every metric; the default), combinations, aggregates or
    pooled.

    plan_or_path: the sweep file's path, or the sweep's text (a str with a line break), whose
    `base` is then relative to base_dir (default: the current directory). out: the output
    directory (required). set: --set PATH=VALUE overrides for every run. db: keep every run's
    event log. progress: the command's progress bar on stderr.

    A bad sweep file raises ScenarioError with the command's message; Ctrl-C interrupts the
    sweep as the command's SIGINT does (the runs done are kept) and raises KeyboardInterrupt."""
    if out is None:
        raise TypeError("sweep: out (the output directory) is required")
    if table not in _TABLES:
        raise ValueError(f"sweep: table must be one of {', '.join(_TABLES)}, not {table!r}")
    if isinstance(set, str):
        set = [set]
    sets = list(set)
    for s in sets:
        if not isinstance(s, str):
            raise TypeError(f"sweep: each set must be a str PATH=VALUE, not {type(s).__name__}")
    jobs = _int("jobs", jobs, 1, 4096)
    threads = _int("threads", threads, 1, 256)
    out = os.fsdecode(os.fspath(out))
    if "\0" in out or any("\0" in s for s in sets):
        raise ValueError("sweep: embedded null character")
    import sqlite3

    import pandas  # here, so that `import dmpcsim` needs no pandas (nor spends time on it)

    exe = dmpcsim_executable()
    path, temporary = _plan_file(plan_or_path, base_dir)
    try:
        cmd = [exe, "sweep", path, "--out", out, "-j", str(jobs), "--threads", str(threads)]
        for s in sets:
            cmd += ["--set", s]
        if db:
            cmd.append("--db")
        if not progress:
            cmd.append("--quiet")
        _run_command(cmd, path if temporary else None, progress)
    finally:
        if temporary:
            os.unlink(path)
    with sqlite3.connect(f"file:{os.path.join(out, 'results.sqlite')}?mode=ro", uri=True) as con:
        return pandas.read_sql(f"SELECT * FROM {table}", con)


def _run_command(cmd, temporary, progress):
    """Runs the command; on Ctrl-C lets it finish as on its own SIGINT, then raises."""
    import signal
    import subprocess
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=None if progress else subprocess.PIPE, text=True, errors="replace")
    try:
        _, err = proc.communicate()
    except KeyboardInterrupt:
        proc.send_signal(signal.SIGINT)  # a terminal's Ctrl-C reached it too: once more is harmless
        proc.communicate()
        raise
    err = (err or "").strip()
    if temporary:
        err = err.replace(temporary, "<sweep text>")
    if proc.returncode == 0:
        return
    prefix = "dmpcsim sweep: error: "
    last = err.splitlines()[-1] if err else ""
    msg = last[len(prefix):] if last.startswith(prefix) else (err or f"dmpcsim sweep exited with status {proc.returncode}")
    if proc.returncode == 2:
        raise ScenarioError(msg)
    if proc.returncode == 130:
        raise KeyboardInterrupt(msg)
    raise RuntimeError(f"dmpcsim sweep failed (exit status {proc.returncode}): {msg}")
