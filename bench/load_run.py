#!/usr/bin/env python3
"""dmpc_analysis.load_run on a log, then every DataFrame it has: CPU (process time) and
wall seconds per step, the best of REPEAT fresh loads (each in a new Run; the schema and
the imports are warm after the first). docs/PERFORMANCE.md, "Loading a log into pandas".

    ./build/app/dmpcsim run scenarios/paper.textproto --db /tmp/paper.sqlite --quiet
    /usr/bin/python3 bench/load_run.py /tmp/paper.sqlite [REPEAT]

Without a LOG it makes the paper scenario's full log itself (with $DMPCSIM, else
build/app/dmpcsim) in a temporary directory."""
import os
import pathlib
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "analysis"))

TABLES = ["states", "messages", "fates", "admm", "robot_cycles", "faults", "channel", "air_frames"]


def measure(path):
    """[(step, rows, cpu s, wall s)] of one fresh load_run and its tables."""
    from dmpc_analysis import load_run
    out = []
    c0, w0 = time.process_time(), time.perf_counter()
    run = load_run(path)
    out.append(("load_run (open and validate)", "", time.process_time() - c0, time.perf_counter() - w0))
    for name in TABLES:
        c0, w0 = time.process_time(), time.perf_counter()
        df = getattr(run, name)
        out.append((name, len(df), time.process_time() - c0, time.perf_counter() - w0))
    run.close()
    return out


def main():
    args = sys.argv[1:]
    repeat = int(args[1]) if len(args) > 1 else 5
    with tempfile.TemporaryDirectory() as tmp:
        path = args[0] if args else None
        if path is None:
            path = os.path.join(tmp, "paper.sqlite")
            dmpcsim = os.environ.get("DMPCSIM", str(ROOT / "build" / "app" / "dmpcsim"))
            subprocess.run([dmpcsim, "run", str(ROOT / "scenarios" / "paper.textproto"), "--db", path, "--quiet"],
                           check=True)
        c0, w0 = time.process_time(), time.perf_counter()
        import pandas  # noqa: F401 - what the first load_run of a session pays once
        import dmpc_analysis.loaders  # noqa: F401
        imports = (time.process_time() - c0, time.perf_counter() - w0)
        runs = [measure(path) for _ in range(repeat)]
        best = min(runs, key=lambda r: sum(s[2] for s in r))
        print(f"log {path}: {os.path.getsize(path) / 1e6:.1f} MB; best of {repeat} loads (by CPU)")
        print(f"(imports of pandas and dmpc_analysis, once per process: {imports[0]:.3f} s CPU, {imports[1]:.3f} s wall)")
        print("| step | rows | CPU [s] | wall [s] |")
        print("|---|---|---|---|")
        for step, rows, cpu, wall in best:
            print(f"| {step} | {rows} | {cpu:.3f} | {wall:.3f} |")
        print(f"| **total** | | **{sum(s[2] for s in best):.3f}** | **{sum(s[3] for s in best):.3f}** |")
        totals = sorted(sum(s[2] for s in r) for r in runs)
        print(f"CPU totals of the {repeat} loads: {', '.join(f'{t:.3f}' for t in totals)} s")


if __name__ == "__main__":
    main()
