"""Figures of a sweep, from its results.sqlite (docs/SWEEPS.md).

For each axis x (one per zip group) and each of the metrics below: the metric's mean
against x with its 95% confidence band, one line per combination of the other axes, as
long as that makes at most MAX_LINES lines; otherwise one line per n_max (or a single
line), pooling the runs over the other axes. The statistics are read from results.sqlite's
`pooled` table, which the sweep wrote with the aggregates of the combinations table
(stats.py): nothing is recomputed here.
"""
from collections import OrderedDict

import numpy as np

from . import stats
from . import logfile
from .logfile import clip
from .db import save_figure

METRICS = [
    ("collided", "collision rate", "runs with a collision (fraction)"),
    ("min_distance_m", "minimum distance", "min pairwise distance [m]"),
    ("convergence_time_s", "convergence time", "convergence time [s] (converged runs)"),
]
LINE_FIELD = "admm.n_max"
LINE_STYLES = ["-", "--", "-.", ":"]
MARKERS = ["o", "s", "^", "D", "v", "P", "X", "*"]
MAX_LINES = 8
# What an empty figure says (no ok run of any combination has a value of the metric).
EMPTY_TEXT = {"convergence_time_s": "no run converged: no convergence time to show"}


def open_results(path):
    return logfile.open_results(path)


def axes(db):
    """[(name, field, [labels in order], zip group, unit)]"""
    out = []
    for pos, name, field, z, unit in db.execute("SELECT position, name, field, zip, unit FROM axes ORDER BY position").fetchall():
        labels = [r[0] for r in db.execute("SELECT label FROM axis_values WHERE axis = ? ORDER BY position", (pos,))]
        out.append((name, field, labels, z or "", unit or ""))
    return out


def axis_label(a):
    """The x label of an axis: its name, the scenario field, and the unit if the sweep gave one."""
    return f"{a[0]} ({a[1]})" + (f" [{a[4]}]" if a[4] else "")


def dimensions(ax):
    """The sweep's dimensions: lone axes and zip groups, each named by its first axis."""
    dims, seen = [], set()
    for a in ax:
        if a[3]:
            if a[3] in seen:
                continue
            seen.add(a[3])
        dims.append(a)
    return dims


def line_axes(ax, x):
    """The axes that get one line per value combination in the figures against x."""
    others = [a for a in dimensions(ax) if a[0] != x]
    n = 1
    for a in others:
        n *= len(a[2])
    if n <= MAX_LINES:
        return [a[0] for a in others]
    return [a[0] for a in others if a[1] == LINE_FIELD]


def _num(label):
    try:
        return float(label)
    except (TypeError, ValueError):
        return None


def series(db, ax, metric, x_axis, lines):
    """{line key (tuple of labels of the `lines` axes): (x labels, [(n, mean, sd, lo, hi, runs, distinct)])},
    the ok runs pooled over the axes that are neither x nor in `lines`, as results.sqlite's
    pooled table has them. `ax`: axes(db)."""
    order = [a[0] for a in dimensions(ax)]
    axd = {a[0]: a for a in ax}
    xlabels = axd[x_axis][2]
    kept = [d for d in order if d == x_axis or d in lines]
    table = stats.pooled(db, metric, stats.grouping_name(kept), kept, _label)
    keys = [()]
    for name in lines:
        keys = [k + (l,) for k in keys for l in axd[name][2]]
    nan = float("nan")
    empty = (0, nan, nan, nan, nan, 0, 0)
    out = OrderedDict()
    for k in keys:
        pts = []
        for xl in xlabels:
            labels = dict(zip(lines, k))
            labels[x_axis] = xl
            pts.append(table.get(tuple(_norm(labels[d]) for d in kept), empty))
        out[k] = (xlabels, pts)
    return out


def _label(v):
    return _fmt(v) if isinstance(v, float) else str(v)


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


def shown(label, limit=40):
    """A value label as a tick or legend shows it: a string value keeps its quotes in
    results.sqlite and results.csv ('"bernoulli"', the text format's), not on a figure;
    clipped (a label from elsewhere can be any length)."""
    label = str(label)
    if len(label) >= 2 and label[0] == label[-1] == '"':
        label = label[1:-1]
    return clip(label, limit)


def plot(db, ax_list, metric, title, ylabel, x_axis, lines, pooled, outdir, plt, sweep_name):
    data = series(db, ax_list, metric, x_axis, lines)
    xlabels = next(iter(data.values()))[0]
    xs = [_num(l) for l in xlabels]
    # A categorical axis (a string-valued field such as network.loss.model): its values
    # have no order, so its points are not joined by lines nor by a band between them.
    numeric = all(v is not None for v in xs)
    pos = np.array(xs if numeric else range(len(xlabels)), dtype=float)
    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    # Lines that coincide (e.g. n_max = 3 and n_max = 5 when both converge) stay visible:
    # each has its own marker and line style, earlier lines have larger open markers, and the
    # points are dodged sideways by a small fraction of the axis (the data are not changed).
    span = (pos.max() - pos.min()) if len(pos) > 1 else 1.0
    count = len(data)
    for idx, (k, (_, pts)) in enumerate(data.items()):
        mean = np.array([p[1] for p in pts])
        lo = np.array([p[3] for p in pts])
        hi = np.array([p[4] for p in pts])
        label = ", ".join(f"{n} = {shown(v)}" for n, v in zip(lines, k)) or "all runs"
        # categorical: points dodged further apart, so that each category's group reads as one
        shift = pos + (idx - (count - 1) / 2) * (0.012 * span if numeric else min(0.08, 0.6 / max(1, count)))
        line, = ax.plot(shift, mean, ls=LINE_STYLES[idx % len(LINE_STYLES)] if numeric else "none",
                        marker=MARKERS[idx % len(MARKERS)],
                        lw=1.3, ms=max(3.0, 8.0 - 1.2 * idx), mfc="none", mew=1.3, label=label, zorder=3 + idx)
        ok = ~(np.isnan(lo) | np.isnan(hi))
        if numeric:
            ax.fill_between(shift[ok], lo[ok], hi[ok], color=line.get_color(), alpha=0.12, lw=0)
        # The bootstrap interval need not be centred on the mean (nor, for a skewed sample,
        # contain it): the band shows it as it is; the bars are clipped at the mean.
        ax.errorbar(shift[ok], mean[ok], yerr=[np.maximum(mean[ok] - lo[ok], 0), np.maximum(hi[ok] - mean[ok], 0)], fmt="none",
                    ecolor=line.get_color(), elinewidth=0.8, capsize=2, alpha=0.7, zorder=2 + idx)
    # No ok run has a value (convergence time: none converged): said, not a blank plot.
    empty = EMPTY_TEXT.get(metric, "no run has a value") if all(np.isnan(p[1]) for _, pts in data.values() for p in pts) else None
    if empty:
        ax.text(0.5, 0.5, empty, transform=ax.transAxes, ha="center", va="center", color="#777")
    if not numeric:
        ax.set_xticks(pos)
        ax.set_xticklabels([shown(l) for l in xlabels])
        ax.set_xlim(pos.min() - 0.5, pos.max() + 0.5)
    ax.set_xlabel(axis_label(next(a for a in ax_list if a[0] == x_axis)))
    ax.set_ylabel(ylabel)
    sub = f"\n(pooled over {', '.join(pooled)})" if pooled else ""
    ax.set_title(f"{clip(sweep_name, 60)}: {title} against {clip(x_axis, 40)} "
                 f"(mean, 95% CI {'band' if numeric else 'bars'}){sub}", fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    name = f"sweep_{metric}_vs_{x_axis}"
    paths = save_figure(fig, outdir, name)
    plt.close(fig)
    return name, paths, data, empty  # empty: what the figure says instead of values, or None


def caveats(metric, data):
    """What a caption must add about the points drawn: intervals from two runs, and for
    the convergence time how many runs it is the mean of."""
    pts = [p for _, ps in data.values() for p in ps]
    out = []
    if metric == "convergence_time_s":
        converged, runs = sum(p[0] for p in pts), sum(p[5] for p in pts)
        out.append(f"{converged} of {runs} runs converged; the times are theirs")
    if any(p[0] == 2 for p in pts):
        out.append("some points rest on n = 2 runs: an interval from two values (bootstrap or Wilson) "
                   "says little about the spread")
    return out


def distinct_text(runs, failed, distinct):
    """'5 runs, 1 distinct: the seed varies nothing here' for a combination whose ok runs
    all have one fingerprint."""
    ok = runs - failed
    text = f"{ok} run{'s' if ok != 1 else ''}, {distinct} distinct"
    if ok > 1 and distinct == 1:
        text += ": the seed varies nothing here"
    return text


def report(results_path, outdir, source=""):
    db = open_results(results_path)  # refuses before anything is written
    try:
        return _report(db, results_path, outdir, source)
    finally:
        db.close()


def _report(db, results_path, outdir, source):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from . import html

    outdir.mkdir(parents=True, exist_ok=True)
    name, planned, combos, seeds, present = db.execute(
        "SELECT name, planned_runs, combinations, seeds, runs_present FROM sweep").fetchone()
    ax = axes(db)
    metric_cols = {r[0] for r in db.execute("SELECT column_name FROM metrics")}
    data, figs = {}, []
    for x in [a[0] for a in dimensions(ax)]:
        lines = line_axes(ax, x)
        pooled = [a[0] for a in dimensions(ax) if a[0] != x and a[0] not in lines]
        for metric, title, ylabel in METRICS:
            if metric not in metric_cols:
                continue
            fname, paths, d, empty = plot(db, ax, metric, title, ylabel, x, lines, pooled, outdir, plt, name)
            data[fname] = d
            caption = f"{title} against {x}" + (f", one line per {' and '.join(lines)}" if lines else "")
            if pooled:
                caption += f", pooled over {', '.join(pooled)}"
            if empty:
                caption += f" (empty: {empty})"
            for note in caveats(metric, d):
                caption += f"; {note}"
            figs.append((caption, paths[0].name, paths[1].name))
    failed = db.execute("SELECT count(*) FROM runs WHERE status = 'failed'").fetchone()[0]
    overview = [("sweep", name), ("runs planned", planned), ("runs present", present), ("failed runs", failed),
                ("combinations", combos), ("seeds per combination", seeds),
                ("axes", ", ".join(f"{a[0]} ({a[1]}: {len(a[2])} values)" for a in ax))]
    header = [a[0] for a in ax] + ["runs", "failed", "distinct runs"] + [f"{t} mean [95% CI]" for m, t, _ in METRICS if m in metric_cols]
    rows = [("__header__", header)]
    cols = ", ".join(f'"{a[0]}"' for a in ax)
    sel = ", ".join(f'"{m}_mean", "{m}_ci95_low", "{m}_ci95_high"' for m, _, _ in METRICS if m in metric_cols)
    same = 0
    for r in db.execute(f"SELECT {cols + ', ' if cols else ''}runs, failed, distinct_runs{', ' + sel if sel else ''} FROM combinations ORDER BY combination"):
        r = list(r)
        k = len(ax) + 3
        cells = r[:k - 1]
        cells.append(distinct_text(r[k - 3], r[k - 2], r[k - 1]))
        same += r[k - 3] - r[k - 2] > 1 and r[k - 1] == 1
        while k < len(r):
            m, lo, hi = r[k:k + 3]
            cells.append("–" if m is None else f"{m:.3g} [{'–' if lo is None else f'{lo:.3g}'}, {'–' if hi is None else f'{hi:.3g}'}]")
            k += 3
        rows.append(tuple(cells))
    if same:
        overview.append(("distinct runs", f"{same} of {combos} combinations have identical runs (equal fingerprints): "
                                          "the seed varies nothing there: their bootstrap interval is a point, and a rate's "
                                          "Wilson interval counts the copies as independent trials, so neither says "
                                          "anything about spread"))
    html.write_index(outdir / "index.html", f"dmpcsim sweep report: {name}",
                     [("Sweep", overview), ("Combinations", rows)], figs, source=source or str(results_path))
    return data
