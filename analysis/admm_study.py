#!/usr/bin/env python3
"""The tables of docs/ADMM.md, "The variants compared", from the logs that
docs/admm_study/run.sh writes: OUT/<condition>/seed<k>/<variant>.sqlite, each the
replay of one variant on the recorded network of that condition and seed. Reads only
the SQLite files (their run.summary_json).

    /usr/bin/python3 analysis/admm_study.py OUT > OUT/tables.md

Each cell is the mean over the seeds with a 95 % Student-t interval (mean +- t s/sqrt(n));
convergence time is over the runs that converged, with their count.
"""
import json
import math
import sqlite3
import sys
from pathlib import Path

VARIANTS = ["paper", "residual_balancing", "relaxed", "stale_weighted", "async"]
# The conditions of docs/admm_study/run.sh, by directory, in the doc's order with its titles.
# A directory not listed comes after them, titled by its name.
CONDITIONS = [
    ("bernoulli_0", "Bernoulli loss 0 % (the ideal network: paper.textproto)"),
    ("bernoulli_10", "Bernoulli loss 10 % (paper_loss10)"),
    ("bernoulli_30", "Bernoulli loss 30 % (paper_loss10, network.loss.p=0.3)"),
    ("bernoulli_50", "Bernoulli loss 50 % (paper_loss10, network.loss.p=0.5)"),
    ("gilbert_elliott_10_burst5", "Gilbert–Elliott bursts, mean loss 10 %, mean burst 5 (paper_burst)"),
    ("latency_20ms_windows_10ms", "Latency 20 ms ± 5 ms, update and z windows 10 ms (paper_latency with "
                                  "timing.update_window_s=0.01, z_window_s=0.01)"),
    ("crash", "A robot crashes at 15 s (paper_crash)"),
    ("wifi_dcf", "The shared wireless channel, 802.11p DCF (paper_wifi)"),
]
# Two-sided 95 % Student-t quantiles for 1..30 degrees of freedom.
T95 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
       2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042]


def summary(path):
    con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        (text, status), = con.execute("SELECT summary_json, status FROM run").fetchall()
    finally:
        con.close()
    if status != "finished" or not text:
        raise SystemExit(f"{path}: run status {status}, no summary")
    return json.loads(text)


def cell(values, digits=3):
    n = len(values)
    if n == 0:
        return "—"
    m = sum(values) / n
    if n == 1:
        return f"{m:.{digits}f} (n = 1)"
    sd = math.sqrt(sum((v - m) ** 2 for v in values) / (n - 1))
    h = T95[min(n - 1, 30) - 1] * sd / math.sqrt(n)
    return f"{m:.{digits}f} ± {h:.{digits}f}"


def main(argv):
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    out = Path(argv[1])
    if not out.is_dir():
        print(f"{out}: not a directory (run docs/admm_study/run.sh {out} first)", file=sys.stderr)
        return 2
    titles = dict(CONDITIONS)
    order = {name: k for k, (name, _) in enumerate(CONDITIONS)}
    conditions = sorted((p for p in out.iterdir() if p.is_dir()), key=lambda p: (order.get(p.name, len(order)), p.name))
    if not conditions:
        print(f"{out}: no condition directories (run docs/admm_study/run.sh first)", file=sys.stderr)
        return 2
    for cond in conditions:
        seeds = sorted(p for p in cond.iterdir() if p.is_dir() and p.name.startswith("seed"))
        print(f"#### {titles.get(cond.name, cond.name)}\n\n{len(seeds)} seed{'' if len(seeds) == 1 else 's'}.\n")
        print("| variant | colliding pairs | runs with a collision | min distance (m) | convergence time (s) | messages sent |"
              " final primal residual (mean, m/s) | final dual residual (mean) |")
        print("|---|---|---|---|---|---|---|---|")
        for v in VARIANTS:
            s = [summary(d / f"{v}.sqlite") for d in seeds if (d / f"{v}.sqlite").exists()]
            if not s:
                continue
            conv = [x["convergence_time_s"] for x in s if "convergence_time_s" in x]
            row = [v, cell([x["collisions"] for x in s], 1), f"{sum(1 for x in s if x['collisions'] > 0)} of {len(s)}",
                   cell([x["min_distance_m"] for x in s]), f"{cell(conv, 1)} ({len(conv)} of {len(s)} converged)",
                   cell([float(x["messages"]["sent"]) for x in s], 0),
                   cell([x["admm"]["primal_residual"]["mean"] for x in s], 4),
                   cell([x["admm"]["dual_residual"]["mean"] for x in s], 4)]
            print("| " + " | ".join(row) + " |")
        print()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
