#!/usr/bin/env python3
"""dmpcsim report: plots (PNG, SVG) and index.html for a run log or a sweep.

    python3 analysis/report.py run.sqlite -o report/       # a run (dmpcsim run --db)
    python3 analysis/report.py out/loss -o report/         # a sweep directory
    python3 analysis/report.py out/loss/results.sqlite -o report/

`dmpcsim report PATH -o DIR` runs this script. Reads only the SQLite files.
"""
import argparse
import os
import pathlib
import sqlite3
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

from dmpc_analysis import run_plots, sweep_plots  # noqa: E402


def kind_of(path):
    db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        names = {r[0] for r in db.execute("SELECT name FROM sqlite_master")}
    except sqlite3.DatabaseError as e:
        raise SystemExit(f"dmpcsim report: {path}: not an SQLite file ({e})")
    if {"run", "records"} <= names:
        return "run"
    if {"sweep", "runs", "combinations"} <= names:
        return "sweep"
    raise SystemExit(f"dmpcsim report: {path}: neither a dmpcsim event log nor sweep results")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("path", help="run.sqlite, a sweep directory or its results.sqlite")
    ap.add_argument("-o", "--out", required=True, help="the report directory")
    ap.add_argument("--replay-mode", choices=["auto", "detail", "aggregated"],
                    default=os.environ.get("DMPC_REPLAY_MODE", "auto"),
                    help="replay.html: message detail, aggregates per cycle and edge, or auto (aggregated above "
                         "the size budget; docs/VIEWER.md). Default: $DMPC_REPLAY_MODE or auto")
    ap.add_argument("--replay-budget-mb", type=float, default=float(os.environ.get("DMPC_REPLAY_BUDGET_MB", "5")),
                    help="replay.html's size budget in MB (default: $DMPC_REPLAY_BUDGET_MB or 5)")
    a = ap.parse_args(argv)
    p = pathlib.Path(a.path)
    if p.is_dir():
        p = p / "results.sqlite"
    if not p.exists():
        raise SystemExit(f"dmpcsim report: {p}: no such file")
    out = pathlib.Path(a.out)
    kind = kind_of(p)
    if kind == "run":
        try:
            data = run_plots.report(p, out, a.replay_mode, int(a.replay_budget_mb * 1e6))
        except run_plots.LevelError as e:  # only what was asked for explicitly (--replay-mode detail)
            print(f"dmpcsim report: error: {p}: {e}", file=sys.stderr)
            return 2
    else:
        data = sweep_plots.report(p, out, source=a.path)
    replay = data.pop("replay", None)
    for name, note in data.pop("notes", []):
        print(f"{name}: {note}")
    print(f"wrote {len(data)} figures (PNG and SVG) and {out / 'index.html'}")
    if replay:
        print(f"wrote {out / 'replay.html'} ({replay[0] / 1e6:.2f} MB, {replay[1]} mode)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
