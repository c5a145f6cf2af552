"""Figures of a sweep, from its results.sqlite (docs/SWEEPS.md).

For each axis x other than n_max and each of the metrics below: the metric's mean against
x with its 95% confidence band, one line per value of n_max (if the sweep has that axis).
Runs are pooled over the axes a figure does not show; the statistics are those of
results.sqlite's aggregates (stats.py), so for a sweep of just x and n_max the plotted
values are the combinations table's.
"""
import math
import sqlite3
from collections import OrderedDict

import numpy as np

from . import stats

METRICS = [
    ("collided", "collision rate", "runs with a collision (fraction)"),
    ("min_distance_m", "minimum distance", "min pairwise distance [m]"),
    ("convergence_time_s", "convergence time", "convergence time [s] (converged runs)"),
]
LINE_FIELD = "admm.n_max"


def open_results(path):
    db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    if not {"sweep", "axes", "runs", "combinations"} <= tables:
        raise ValueError(f"{path}: not a dmpcsim sweep results file (docs/SWEEPS.md)")
    return db


def axes(db):
    """[(name, field, [labels in order])]"""
    out = []
    for pos, name, field in db.execute("SELECT position, name, field FROM axes ORDER BY position").fetchall():
        labels = [r[0] for r in db.execute("SELECT label FROM axis_values WHERE axis = ? ORDER BY position", (pos,))]
        out.append((name, field, labels))
    return out


def _num(label):
    try:
        return float(label)
    except (TypeError, ValueError):
        return None


def series(db, metric, x_axis, line_axis):
    """{line label: (x labels, [(n, mean, sd, lo, hi)])} pooling the ok runs over the other axes."""
    ax = {a[0]: a for a in axes(db)}
    xlabels = ax[x_axis][2]
    llabels = ax[line_axis][2] if line_axis else [None]
    cols = [x_axis] + ([line_axis] if line_axis else [])
    sql = f'SELECT {", ".join(chr(34) + c + chr(34) for c in cols)}, "{metric}" FROM runs WHERE status = \'ok\' ORDER BY run'
    groups = OrderedDict()
    for row in db.execute(sql):
        xl = str(row[0]) if not isinstance(row[0], float) else _fmt(row[0])
        ll = (str(row[1]) if not isinstance(row[1], float) else _fmt(row[1])) if line_axis else None
        groups.setdefault((xl, ll), []).append(row[-1])
    out = OrderedDict()
    binary = metric in stats.BINARY
    for ll in llabels:
        pts = []
        for xl in xlabels:
            vals = groups.get((_norm(xl), _norm(ll) if ll is not None else None), [])
            pts.append(stats.aggregate(vals, binary))
        out[ll] = (xlabels, pts)
    return out


def _fmt(v):
    return repr(int(v)) if v == int(v) and abs(v) < 1e15 else repr(v)


def _norm(label):
    """A label as the runs table gives it back (numbers are stored as numbers)."""
    v = _num(label)
    if v is None:
        return label
    if label.strip().lstrip("-").isdigit():
        return str(int(v))
    return _fmt(v)


def plot(db, metric, title, ylabel, x_axis, line_axis, outdir, plt, sweep_name):
    data = series(db, metric, x_axis, line_axis)
    xlabels = next(iter(data.values()))[0]
    xs = [_num(l) for l in xlabels]
    numeric = all(v is not None for v in xs)
    pos = np.array(xs if numeric else range(len(xlabels)), dtype=float)
    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    for ll, (_, pts) in data.items():
        mean = np.array([p[1] for p in pts])
        lo = np.array([p[3] for p in pts])
        hi = np.array([p[4] for p in pts])
        label = f"{line_axis} = {ll}" if line_axis else "all runs"
        line, = ax.plot(pos, mean, "o-", lw=1.3, ms=4, label=label)
        ok = ~(np.isnan(lo) | np.isnan(hi))
        ax.fill_between(pos[ok], lo[ok], hi[ok], color=line.get_color(), alpha=0.18, lw=0)
    if not numeric:
        ax.set_xticks(pos)
        ax.set_xticklabels(xlabels)
    ax.set_xlabel(x_axis)
    ax.set_ylabel(ylabel)
    ax.set_title(f"{sweep_name}: {title} against {x_axis} (mean, 95% CI band)")
    ax.legend(fontsize=8)
    name = f"sweep_{metric}_vs_{x_axis}"
    paths = []
    for ext in ("png", "svg"):
        p = outdir / f"{name}.{ext}"
        fig.savefig(p, dpi=110 if ext == "png" else None, bbox_inches="tight")
        paths.append(p)
    plt.close(fig)
    return name, paths, data


def report(results_path, outdir, source=""):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from . import html

    outdir.mkdir(parents=True, exist_ok=True)
    db = open_results(results_path)
    name, planned, combos, seeds, present = db.execute(
        "SELECT name, planned_runs, combinations, seeds, runs_present FROM sweep").fetchone()
    ax = axes(db)
    line_axis = next((a[0] for a in ax if a[1] == LINE_FIELD), None)
    metric_cols = {r[0] for r in db.execute("SELECT column_name FROM metrics")}
    data, figs = {}, []
    for x in [a[0] for a in ax if a[0] != line_axis] or ([line_axis] if line_axis else []):
        la = line_axis if x != line_axis else None
        for metric, title, ylabel in METRICS:
            if metric not in metric_cols:
                continue
            fname, paths, d = plot(db, metric, title, ylabel, x, la, outdir, plt, name)
            data[fname] = d
            figs.append((f"{title} against {x}" + (f", one line per {la}" if la else ""), paths[0].name, paths[1].name))
    failed = db.execute("SELECT count(*) FROM runs WHERE status = 'failed'").fetchone()[0]
    overview = [("sweep", name), ("runs planned", planned), ("runs present", present), ("failed runs", failed),
                ("combinations", combos), ("seeds per combination", seeds),
                ("axes", ", ".join(f"{a[0]} ({a[1]}: {len(a[2])} values)" for a in ax))]
    header = [a[0] for a in ax] + ["runs", "failed"] + [f"{t} mean [95% CI]" for m, t, _ in METRICS if m in metric_cols]
    rows = [("__header__", header)]
    cols = ", ".join(f'"{a[0]}"' for a in ax)
    sel = ", ".join(f'"{m}_mean", "{m}_ci95_low", "{m}_ci95_high"' for m, _, _ in METRICS if m in metric_cols)
    for r in db.execute(f"SELECT {cols + ', ' if cols else ''}runs, failed{', ' + sel if sel else ''} FROM combinations ORDER BY combination"):
        r = list(r)
        k = len(ax) + 2
        cells = r[:k]
        while k < len(r):
            m, lo, hi = r[k:k + 3]
            cells.append("–" if m is None else f"{m:.3g} [{'–' if lo is None else f'{lo:.3g}'}, {'–' if hi is None else f'{hi:.3g}'}]")
            k += 3
        rows.append(tuple(cells))
    html.write_index(outdir / "index.html", f"dmpcsim sweep report: {name}",
                     [("Sweep", overview), ("Combinations", rows)], figs, source=source or str(results_path))
    return data
