#!/usr/bin/env python3
"""dmpcsim report: plots (PNG, SVG) and index.html for a run log or a sweep.

    python3 analysis/report.py run.sqlite -o report/       # a run (dmpcsim run --db)
    python3 analysis/report.py out/loss -o report/         # a sweep directory
    python3 analysis/report.py out/loss/results.sqlite -o report/

    python3 analysis/report.py a.sqlite b.sqlite --label A --label B -o cmp/   # runs compared

`dmpcsim report PATH... -o DIR` runs this script. Reads only the SQLite files. Several
PATHs (run logs only) are compared: one line per run in each figure, the summaries side by
side and the scenario differences (docs/COMPARE.md).

DIR is created if needed; in an existing directory the report's files replace those of
the same name and other files are left alone. The report is written into a temporary
directory first and moved into DIR at the end, so an error (every check of the input, of
DIR and of the options comes first) leaves DIR as it was. Exit status: 0 ok, 2 bad input
or usage (nothing written), 1 the report failed while being written.
"""
import argparse
import math
import os
import pathlib
import shutil
import sqlite3
import sys
import tempfile

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

PROG = "dmpcsim report"


def _require_modules():
    """The analysis needs numpy and matplotlib: an interpreter without them (DMPC_PYTHON
    naming a bare Python) gets one line naming the module and the interpreter, exit 2."""
    import importlib.util
    for module in ("numpy", "matplotlib"):  # found, not imported: matplotlib's import can talk on stderr
        if importlib.util.find_spec(module) is None:
            print(f"{PROG}: error: the Python interpreter {sys.executable} has no module {module}; install it "
                  f"(Debian: python3-{module}) or set DMPC_PYTHON to an interpreter that has it", file=sys.stderr)
            sys.exit(2)


_require_modules()

from dmpc_analysis import compare, logfile, run_plots, sweep_plots  # noqa: E402

MODES = ["auto", "detail", "aggregated"]
DEFAULT_BUDGET_MB = 5.0


class Refused(Exception):
    """Bad input or usage: one line on stderr, exit 2, nothing written."""


def kind_of(path):
    try:
        return logfile.kind_of(path)
    except logfile.LogError as e:
        raise Refused(str(e))


def budget_mb(text):
    """A replay budget in MB: a finite number above 0; ValueError otherwise."""
    v = float(text)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(text)
    return v


def _budget_arg(text):
    try:
        return budget_mb(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a size in MB (a number above 0)")


def replay_options(a, env):
    """(mode, budget in bytes, the knob that chose the mode) from the options, else the
    environment ($DMPC_REPLAY_MODE, $DMPC_REPLAY_BUDGET_MB: what dmpcsim report reads);
    an empty variable counts as unset."""
    mode, knob = a.replay_mode, f"--replay-mode {a.replay_mode}"
    if mode is None:
        mode = env.get("DMPC_REPLAY_MODE") or "auto"
        knob = f"DMPC_REPLAY_MODE={mode}"
        if mode not in MODES:
            raise Refused(f"DMPC_REPLAY_MODE: '{mode}' is not a replay mode; use {', '.join(MODES[:-1])} or "
                          f"{MODES[-1]} (docs/VIEWER.md)")
    mb = a.replay_budget_mb
    if mb is None:
        text = env.get("DMPC_REPLAY_BUDGET_MB") or str(DEFAULT_BUDGET_MB)
        try:
            mb = budget_mb(text)
        except ValueError:
            raise Refused(f"DMPC_REPLAY_BUDGET_MB: '{text}' is not a size in MB; use a number above 0 "
                          f"(default {DEFAULT_BUDGET_MB:g}; docs/VIEWER.md)")
    return mode, max(1, int(mb * 1e6)), knob


def check_input(p, mode, knob):
    """Everything about the input that can be refused: (kind, source). Opens nothing for
    writing."""
    kind = kind_of(p)  # refuses what is not a regular file before opening it (logfile.check_path)
    try:
        db = run_plots.open_log(p) if kind == "run" else sweep_plots.open_results(p)
    except (ValueError, sqlite3.DatabaseError) as e:  # logfile.LogError: another schema version, a bad value, ...
        raise Refused(str(e) if str(e).startswith(str(p)) else f"{p}: {e}")
    try:
        if kind == "run" and mode == "detail" and run_plots.log_level(db) != "summary":
            # a summary log has no replay.html at all (a note says why); a states log
            # cannot give its detail, which was asked for explicitly
            try:
                run_plots.require_level(db, "full", f"replay.html's message detail ({knob})")
            except run_plots.LevelError as e:
                alt = ("unset DMPC_REPLAY_MODE" if knob.startswith("DMPC_") else "use --replay-mode auto") + \
                      " for the aggregated replay"
                raise Refused(f"{p}: {e}; {alt}")
    finally:
        db.close()
    return kind


def check_compared(paths, labels):
    """Everything about the run logs of a comparison that can be refused: the labels (one
    per PATH, or the files' names), each PATH a run log. Returns the labels."""
    if labels is not None and len(labels) != len(paths):
        raise Refused(f"--label given {len(labels)} time{'s' * (len(labels) != 1)} for {len(paths)} PATHs; give one "
                      f"--label per PATH, in the PATHs' order (or none: each run is labelled by its file's name)")
    for p in paths:
        if p.is_dir():
            raise Refused(f"{p}: a directory (a sweep?); a sweep cannot be compared with other PATHs: give run logs "
                          f"only, or report the sweep alone (dmpcsim report {p} -o DIR)")
    for p in paths:
        if kind_of(p) != "run":
            raise Refused(f"{p}: sweep results; a sweep cannot be compared with other PATHs: give run logs only, or "
                          f"report the sweep alone (dmpcsim report {p} -o DIR)")
        check_input(p, "auto", None)
    if labels is None:
        labels = compare.default_labels(paths)
    else:
        for k, label in enumerate(labels):
            bad = compare.check_label(label)
            if bad:
                raise Refused(f"--label {logfile.clip(repr(label), 60)} (for {paths[k]}) {bad}")
    seen = {}
    for p, label in zip(paths, labels):
        if label in seen:
            same = os.path.realpath(seen[label]) == os.path.realpath(p)
            raise Refused(f"{p}: " + (f"given twice ({seen[label]}); compare a run once" if same else
                                      f"labelled '{label}', as {seen[label]} is; give each run its own --label"))
        seen[label] = p
    return labels


def check_output(out):
    """Refuses an output path that is not (and cannot become) a directory; returns the
    directories that would have to be created, outermost first."""
    if out.exists() or out.is_symlink():
        if not out.is_dir():
            raise Refused(f"{out}: exists and is not a directory; give a directory for the report")
        if not os.access(out, os.W_OK | os.X_OK):
            raise Refused(f"{out}: the report directory is not writable")
        return []
    missing = []
    d = out
    while not (d.exists() or d.is_symlink()):
        missing.append(d)
        if d.parent == d:
            break
        d = d.parent
    if not d.is_dir():
        raise Refused(f"{out}: cannot create the report directory: {d} is not a directory")
    if not os.access(d, os.W_OK | os.X_OK):
        raise Refused(f"{out}: cannot create the report directory: {d} is not writable")
    return missing[::-1]


def _umask():
    m = os.umask(0o022)
    os.umask(m)
    return m


def write_report(out, missing, generate):
    """Runs generate(tmpdir) in a temporary directory and moves its files into out at the
    end. On any error the temporary directory and every directory created here are
    removed, so out is as before."""
    created = []
    tmp = None
    try:
        for d in missing[:-1]:  # the parents; out itself comes from renaming tmp
            d.mkdir()
            created.append(d)
        if missing:
            tmp = pathlib.Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
            os.chmod(tmp, 0o777 & ~_umask())
        else:  # an existing directory (maybe a symbolic link to one, on another file system)
            tmp = pathlib.Path(tempfile.mkdtemp(prefix=".report.", suffix=".tmp", dir=out))
        result = generate(tmp)
        if missing:
            try:
                os.rename(tmp, out)
                tmp = None
            except OSError:
                if not out.is_dir():
                    raise
        if tmp is not None:
            files = sorted(tmp.iterdir())
            # A directory where a file of the report goes cannot be replaced by it: refused
            # before any file is moved, so that out is left as it was.
            for f in files:
                if (out / f.name).is_dir() and not (out / f.name).is_symlink():
                    raise Refused(f"{out / f.name}: is a directory, where the report writes its {f.name}; "
                                  f"nothing written")
            for f in files:
                os.replace(f, out / f.name)
            tmp.rmdir()
            tmp = None
        return result
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
            for d in reversed(created):
                try:
                    d.rmdir()
                except OSError:
                    pass


def main(argv=None, env=None):
    try:
        return _main(argv, env)
    except logfile.Interrupted:
        print(f"{PROG}: error: interrupted; nothing written", file=sys.stderr)
        return 130


def _main(argv, env):
    env = os.environ if env is None else env
    if argv is None:  # the command line (not a test calling main): signals end it with 130
        logfile.install_signal_handlers()
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("path", nargs="+", help="run.sqlite, a sweep directory or its results.sqlite; or several run "
                                            "logs, compared (docs/COMPARE.md)")
    ap.add_argument("--label", action="append", default=None, metavar="NAME",
                    help="the name of a run compared, once per PATH in their order (default: the file's name)")
    ap.add_argument("-o", "--out", required=True, help="the report directory (created if needed)")
    ap.add_argument("--replay-mode", choices=MODES, default=None,
                    help="replay.html: message detail, aggregates per cycle and edge, or auto (aggregated above "
                         "the size budget; docs/VIEWER.md). Default: $DMPC_REPLAY_MODE or auto")
    ap.add_argument("--replay-budget-mb", type=_budget_arg, default=None, metavar="MB",
                    help=f"replay.html's size budget in MB, above 0 (default: $DMPC_REPLAY_BUDGET_MB or "
                         f"{DEFAULT_BUDGET_MB:g})")
    a = ap.parse_args(argv)
    out = pathlib.Path(os.path.normpath(a.out))  # newA/../repB is repB, as the shell and dmpcsim read it
    if len(a.path) > 1 or a.label is not None:
        return _compare(a, out)
    p = pathlib.Path(a.path[0])
    try:
        mode, budget, knob = replay_options(a, env)
        if p.is_dir():  # a sweep directory: its files are checked, named inside it
            p = logfile.check_sweep_dir(p)
        kind = check_input(p, mode, knob)
        missing = check_output(out)
    except (Refused, logfile.LogError) as e:
        print(f"{PROG}: error: {logfile.one_line(e)}", file=sys.stderr)
        return 2

    def generate(d):
        if kind == "run":
            return run_plots.report(p, d, mode, budget)
        return sweep_plots.report(p, d, source=a.path[0])

    try:
        data = write_report(out, missing, generate)
    except _FAILURES as e:
        return _failed(e, out, f"{p}: cannot read it", f"{p}: cannot make a report from it",
                       ((run_plots.LevelError, lambda e: f"{p}: {e}"),))  # LevelError: checked above; kept for safety
    replay = data.pop("replay", None)
    for name, note in data.pop("notes", []):
        print(f"{name}: {note}")
    print(f"wrote {len(data)} figures (PNG and SVG) and {out / 'index.html'}")
    if replay:
        print(f"wrote {out / 'replay.html'} ({replay[0] / 1e6:.2f} MB, {replay[1]} mode)")
    return 0


# What write_report can end with besides its report: each is one line on stderr, never a
# traceback (a log from elsewhere, issue #30), and nothing written.
_FAILURES = (Exception, KeyboardInterrupt, logfile.Interrupted)


def _failed(e, out, unreadable, unmade, special=()):
    """Prints why the report into `out` failed with `e` and returns the exit status.

    `unreadable` says what SQLite could not read, `unmade` what could not be made of
    anything else; `special` holds (exception type, its message) pairs tried after a
    refusal and before the rest."""
    rc = 2
    if isinstance(e, Refused):
        msg = logfile.one_line(e)
    elif (text := next((f(e) for kind, f in special if isinstance(e, kind)), None)) is not None:
        msg = text
    elif isinstance(e, logfile.LogError):  # found while reading a figure's data
        msg = f"{logfile.one_line(e)}; nothing written"
    elif isinstance(e, sqlite3.DatabaseError):
        msg = f"{unreadable} ({logfile.one_line(e, 200)}); nothing written"
    elif isinstance(e, OSError):
        msg, rc = f"{out}: cannot write the report ({e.strerror or e}); nothing written", 1
    elif isinstance(e, (KeyboardInterrupt, logfile.Interrupted)):
        msg, rc = "interrupted; nothing written", 130
    else:
        msg = f"{unmade} ({type(e).__name__}: {logfile.one_line(e, 200)}); nothing written"
    print(f"{PROG}: error: {msg}", file=sys.stderr)
    return rc


def _compare(a, out):
    """Several run logs compared (docs/COMPARE.md): every check first, then the report."""
    paths = [pathlib.Path(x) for x in a.path]
    try:
        if len(paths) < 2:
            raise Refused("--label names the runs compared; with one PATH there is nothing to compare (give two or "
                          "more run logs, or no --label)")
        for opt, v in (("--replay-mode", a.replay_mode), ("--replay-budget-mb", a.replay_budget_mb)):
            if v is not None:
                raise Refused(f"{opt}: a comparison writes no replay.html; report each run alone for its replay")
        labels = check_compared(paths, a.label)
        missing = check_output(out)
    except (Refused, logfile.LogError) as e:
        print(f"{PROG}: error: {logfile.one_line(e)}", file=sys.stderr)
        return 2
    try:
        data = write_report(out, missing, lambda d: compare.report(paths, labels, d))
    except _FAILURES as e:
        return _failed(e, out, "cannot read a log", "cannot compare the runs",
                       ((compare.TextFormatError, lambda e: f"a log's run.scenario_text is not text format "
                                                            f"({logfile.one_line(e, 200)}); nothing written"),))
    notes = data.pop("notes", [])
    for name, note in notes:
        print(f"{name}: {note}")
    print(f"compared {len(paths)} runs ({', '.join(labels)}): wrote {len(data)} figures (PNG and SVG) and "
          f"{out / 'index.html'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
