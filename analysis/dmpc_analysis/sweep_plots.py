"""Figures of a sweep, from its results.sqlite (docs/SWEEPS.md).

For each axis x (one per zip group) and each of the metrics below: the metric's mean
against x with its 95% confidence band, one line per combination of the other axes, as
long as that makes at most MAX_LINES lines. Otherwise the figure is faceted: one panel
per value of one of the other dimensions (the facet: the one with the fewest values that
is not admm.n_max), one line per combination of the rest (or, if those are still more than
MAX_LINES, one line per n_max, pooling the runs over the others). Where no facet fits (no
candidate with at most MAX_PANELS values, or a grouping the pooled table does not hold),
one line per n_max (or a single line), pooling the runs over the other axes, as before.
The statistics are read from results.sqlite's `pooled` table, which the sweep wrote with
the aggregates of the combinations table (stats.py): nothing is recomputed here, but for
the stale share (stale / delivered messages per run), a ratio of two metrics that the
sweep does not aggregate: its figure shows the mean of the runs' shares and their range
(stats.run_ratio), said so in its title and caption.

The channel figures (busy fraction, collision loss, stale share) are drawn only for a
sweep with runs on a shared radio channel (a run that put frames on the air): an ideal
channel's summary gives 0 for them, which would be empty figures.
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
MAX_PANELS = 8  # a facet with more values than this is not drawn: the figure pools instead
PANEL_COLUMNS = 3
# Drawn only for a sweep with runs on a shared radio channel (shared_channel): the summary's
# channel figures (docs/SUMMARY.md) and the stale share, a ratio computed per run (RATIOS).
CHANNEL_METRICS = [
    ("channel_busy_fraction_mean", "channel busy fraction", "medium sensed busy\n(fraction of the run, mean over robots)"),
    ("channel_collision_loss", "collision loss", "lost to collision + preamble_missed\n(fraction of the air's decisions)"),
    ("stale_share", "stale share", "stale / delivered messages (fraction)"),
]
# A figure of a ratio of two metrics, per run: {name: (numerator column, denominator column)}.
RATIOS = {"stale_share": ("messages_stale", "messages_delivered")}
# What a caption says of how a channel figure's value is defined.
DEFINITIONS = {
    "channel_busy_fraction_mean": "the busy fraction is the share of the run a robot sensed the medium busy "
                                  "(carrier sense, receiving or sending), mean over the robots "
                                  "(the summary's channel.busy_fraction_mean; 0 on the ideal channel)",
    "channel_collision_loss": "the collision loss is, of the messages neighbours were sent and the air decided "
                              "(delivered, collision, preamble_missed, half_duplex, below_sensitivity), the share "
                              "lost to collision + preamble_missed (the summary's channel.collision_loss; 0 on the "
                              "ideal channel)",
    "stale_share": "the stale share is each run's messages_stale / messages_delivered (delivered messages a robot "
                   "threw away because they arrived after their waiting window), averaged over the runs by the "
                   "report: it is not a sweep metric, so the band is the range of the runs (min to max), "
                   "not a confidence interval",
}
# What an empty figure says (no ok run of any combination has a value of the metric).
EMPTY_TEXT = {"convergence_time_s": "no run converged: no convergence time to show"}


def open_results(path):
    return logfile.open_results(path)


axes = stats.axes  # [(name, field, [labels in order], zip group, unit)]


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


def _count(dims):
    """How many value combinations the dimensions have."""
    n = 1
    for a in dims:
        n *= len(a[2])
    return n


def layout(ax, x, available=None):
    """(facet, lines, pooled) of the figures against x, as dimension names: the dimension
    with one panel per value (None: a single panel), those with one line per value
    combination, and those the runs are pooled over.

    Every other dimension gets lines while they make at most MAX_LINES lines. Beyond that,
    the facet is the other dimension (a lone axis or a zip group) with the fewest values
    (the first of them in axis order) that is not admm.n_max and has 2 to MAX_PANELS
    values; the rest get lines if they make at most MAX_LINES, else only n_max does and the
    others are pooled. Without such a dimension, or when the pooled table holds no grouping
    by x, the facet and the lines (`available`: the set of its grouping names; None: any;
    it holds the groupings by up to two dimensions and by all), there is no facet: one line
    per n_max (or a single line), pooled over the others."""
    dims = dimensions(ax)
    others = [a for a in dims if a[0] != x]
    if _count(others) <= MAX_LINES:
        return None, [a[0] for a in others], []
    n_max = [a[0] for a in others if a[1] == LINE_FIELD]
    unfaceted = (None, n_max, [a[0] for a in others if a[0] not in n_max])
    candidates = [a for a in others if a[1] != LINE_FIELD and 1 < len(a[2]) <= MAX_PANELS]
    if not candidates:
        return unfaceted
    facet = min(candidates, key=lambda a: len(a[2]))[0]  # min keeps the first of equals
    rest = [a for a in others if a[0] != facet]
    fits = _count(rest) <= MAX_LINES
    lines = [a[0] for a in rest if fits or a[1] == LINE_FIELD]
    kept = [a[0] for a in dims if a[0] in (x, facet) or a[0] in lines]
    if available is not None and stats.grouping_name(kept) not in available:
        return unfaceted
    return facet, lines, [a[0] for a in rest if a[0] not in lines]


def line_axes(ax, x, available=None):
    """The axes that get one line per value combination in the figures against x (layout)."""
    return layout(ax, x, available)[1]


def _num(label):
    try:
        return float(label)
    except (TypeError, ValueError):
        return None


class Panels(OrderedDict):
    """A faceted figure's data: {facet value label: what series() returns for the runs of
    that value}, in the facet's value order; `facet` names the facet dimension."""

    def __init__(self, facet=None):
        super().__init__()
        self.facet = facet


def series(db, ax, metric, x_axis, lines, facet=None):
    """{line key (tuple of labels of the `lines` axes): (x labels, [(n, mean, sd, lo, hi, runs, distinct)])},
    the ok runs pooled over the axes that are neither x nor in `lines` (nor the facet), as
    results.sqlite's pooled table has them; for a RATIOS metric, stats.run_ratio of the runs
    table (lo and hi: the range of the runs). With a facet: Panels, one such dict per facet
    value. `ax`: axes(db)."""
    order = [a[0] for a in dimensions(ax)]
    axd = {a[0]: a for a in ax}
    xlabels = axd[x_axis][2]
    kept = [d for d in order if d in (x_axis, facet) or d in lines]
    if metric in RATIOS:
        table = stats.run_ratio(db, *RATIOS[metric], kept, _label)
    else:
        table = stats.pooled(db, metric, stats.grouping_name(kept), kept, _label)
    keys = [()]
    for name in lines:
        keys = [k + (l,) for k in keys for l in axd[name][2]]
    nan = float("nan")
    empty = (0, nan, nan, nan, nan, 0, 0)

    def lines_of(fixed):
        out = OrderedDict()
        for k in keys:
            pts = []
            for xl in xlabels:
                labels = dict(zip(lines, k))
                labels.update(fixed)
                labels[x_axis] = xl
                pts.append(table.get(tuple(_norm(labels[d]) for d in kept), empty))
            out[k] = (xlabels, pts)
        return out

    if facet is None:
        return lines_of({})
    panels = Panels(facet)
    for v in axd[facet][2]:
        panels[v] = lines_of({facet: v})
    return panels


def panel_series(data):
    """The series of each panel of a figure's data (one for a figure without facet)."""
    return list(data.values()) if isinstance(data, Panels) else [data]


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


def facet_title(ax_list, facet, label):
    """A panel's title: the facet's value with its unit ('team = 8 robots') and those of the
    axes zipped with it ('(curve_radius_m = 1.146 m)')."""
    a = next(a for a in ax_list if a[0] == facet)
    i = a[2].index(label)

    def one(b):
        return f"{clip(b[0], 30)} = {shown(b[2][i], 30)}" + (f" {clip(b[4], 30)}" if b[4] else "")
    partners = [b for b in ax_list if a[3] and b[3] == a[3] and b[0] != facet]
    return clip(one(a) + (f" ({', '.join(one(b) for b in partners)})" if partners else ""), 70)


def _draw(ax, data, lines, pos, numeric):
    """Draws the lines of one panel (data: a series() dict) into ax; returns True when no
    point has a value."""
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
    return all(np.isnan(p[1]) for _, pts in data.values() for p in pts)


def _categories(ax, pos, xlabels, rotate=False):
    ax.set_xticks(pos)
    ax.set_xticklabels([shown(l) for l in xlabels], rotation=30 if rotate else 0, ha="right" if rotate else "center")
    ax.set_xlim(pos.min() - 0.5, pos.max() + 0.5)


def _metric_labels(metric):
    """(title, y label) of a metric: METRICS' and CHANNEL_METRICS', else its name."""
    for m, title, ylabel in METRICS + CHANNEL_METRICS:
        if m == metric:
            return title, ylabel
    return metric, metric


def sweep_layout(sweep, x):
    """(facet, lines, pooled) of the figures against dimension x (layout), with the
    groupings the sweep's pooled table holds."""
    available = sweep.figure_data("groupings", lambda db: {r[0] for r in db.execute("SELECT DISTINCT grouping FROM pooled")})
    return layout(sweep.axes, x, available)


def _sweep_of(sweep):
    from .loaders import Sweep
    return sweep if isinstance(sweep, Sweep) else Sweep(sweep)


def panel_count(sweep, y, x=None):
    """How many Axes plot_sweep(sweep, y, x) draws into: 1, or the facet's values."""
    sweep = _sweep_of(sweep)
    x = x or dimensions(sweep.axes)[0][0]
    facet = sweep_layout(sweep, x)[0]
    return 1 if facet is None else len(next(a for a in sweep.axes if a[0] == facet)[2])


def plot_sweep(sweep, y="min_distance_m", x=None, ax=None):
    """The metric y (a metric column of the runs table: collided, min_distance_m,
    convergence_time_s, channel_collision_loss, ..., or stale_share) against the axis or
    zip group x (default: the first), one line per combination of the other dimensions
    (layout: pooled or faceted above MAX_LINES lines), mean with the 95% CI band and bars
    from results.sqlite's pooled table. Draws into ax: one Axes, or for a faceted figure a
    sequence of at least panel_count(sweep, y, x) Axes (one per facet value, titled with
    it); ax=None makes the figure. Returns ax (or the Axes it made)."""
    sweep = _sweep_of(sweep)
    return _plot_sweep(sweep, y, x, ax)[0]


def _plot_sweep(sweep, metric, x_axis, ax):
    """plot_sweep: (what it drew into, data (series), empty, empty panels, (facet, lines, pooled))."""
    ax_list = sweep.axes
    x_axis = x_axis or dimensions(ax_list)[0][0]
    facet, lines, pooled = sweep_layout(sweep, x_axis)
    title, ylabel = _metric_labels(metric)
    data = sweep.figure_data(("series", metric, x_axis),
                             lambda db: series(db, ax_list, metric, x_axis, lines, facet))
    xlabels = ax_list[[a[0] for a in ax_list].index(x_axis)][2]
    xs = [_num(l) for l in xlabels]
    # A categorical axis (a string-valued field such as network.loss.model): its values
    # have no order, so its points are not joined by lines nor by a band between them.
    numeric = all(v is not None for v in xs)
    pos = np.array(xs if numeric else range(len(xlabels)), dtype=float)
    # No ok run has a value (convergence time: none converged): said, not a blank plot.
    empty_text = EMPTY_TEXT.get(metric, "no run has a value")
    xlabel = axis_label(next(a for a in ax_list if a[0] == x_axis))
    if ax is None:
        import matplotlib.pyplot as plt
        n = panel_count(sweep, metric, x_axis)
        if n == 1:
            _, ax = plt.subplots(figsize=(7.0, 4.2))
        else:
            ncols = min(n, PANEL_COLUMNS)
            _, grid = plt.subplots(-(-n // ncols), ncols, sharex=True, sharey=True, squeeze=False,
                                   layout="constrained", figsize=(3.4 * ncols + 1.9, 2.8 * -(-n // ncols) + 1.1))
            ax = grid
    if facet is None:
        one = ax if hasattr(ax, "plot") else list(np.ravel(ax))[0]
        empty = empty_text if _draw(one, data, lines, pos, numeric) else None
        empty_panels = []
        if empty:
            one.text(0.5, 0.5, empty, transform=one.transAxes, ha="center", va="center", color="#777")
        if not numeric:
            _categories(one, pos, xlabels)
        one.set_xlabel(xlabel)
        one.set_ylabel(ylabel)
        one.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
        return ax, data, empty, empty_panels, (facet, lines, pooled)
    cells = [ax] if hasattr(ax, "plot") else list(np.ravel(ax))
    if len(cells) < len(data):
        raise ValueError(f"plot_sweep: {clip(metric, 40)} against {x_axis} has one panel per {facet} "
                         f"({len(data)} panels): give that many Axes, not {len(cells)}")
    rotate = not numeric and max(len(shown(l)) for l in xlabels) > 6
    empty_panels = []
    for i, (value, d) in enumerate(data.items()):
        a = cells[i]
        if _draw(a, d, lines, pos, numeric):
            empty_panels.append(value)
            a.text(0.5, 0.5, empty_text.replace(": ", ":\n"), transform=a.transAxes, ha="center",
                   va="center", color="#777", fontsize=8)
        a.set_title(facet_title(ax_list, facet, value), fontsize=9)
        if not numeric:
            _categories(a, pos, xlabels, rotate)
        a.grid(alpha=0.25, lw=0.5)
    for a in cells[len(data):]:
        a.axis("off")
    empty = empty_text if len(empty_panels) == len(data) else None
    return ax, data, empty, empty_panels, (facet, lines, pooled)


def plot(sweep, metric, x_axis, outdir, plt):
    """The report's figure of metric against x_axis, drawn by plot_sweep and saved: (name,
    paths, data, empty, empty panels). data: series(); empty: what the figure says
    instead of values when no panel has one, or None; empty panels: the facet labels of
    the panels without a value."""
    facet, lines, pooled = sweep_layout(sweep, x_axis)
    title, ylabel = _metric_labels(metric)
    shape = "band" if all(_num(l) is not None for l in next(a for a in sweep.axes if a[0] == x_axis)[2]) else "bars"
    what = (f"mean of the runs, their range as {shape}" if metric in RATIOS else f"mean, 95% CI {shape}")
    sub = f"\n(pooled over {', '.join(pooled)})" if pooled else ""
    if facet is None:
        fig, ax = plt.subplots(figsize=(7.0, 4.2))
        _, data, empty, empty_panels, _ = _plot_sweep(sweep, metric, x_axis, ax)
        ax.set_title(f"{clip(sweep.name, 60)}: {title} against {clip(x_axis, 40)} ({what}){sub}", fontsize=10)
    else:
        # One panel per facet value, PANEL_COLUMNS to a row, sharing both axes (so that the
        # panels compare at a glance); the legend, the same for every panel, goes into the
        # first free cell of the grid, else beside the first row.
        n = panel_count(sweep, metric, x_axis)
        ncols = min(n, PANEL_COLUMNS)
        nrows = -(-n // ncols)
        spare = nrows * ncols - n
        fig, grid = plt.subplots(nrows, ncols, sharex=True, sharey=True, squeeze=False, layout="constrained",
                                 figsize=(3.4 * ncols + (0 if spare else 1.9), 2.8 * nrows + 1.1))
        cells = list(grid.flat)
        _, data, empty, empty_panels, _ = _plot_sweep(sweep, metric, x_axis, cells)
        for i in range(n):
            if i + ncols >= n:  # no panel below: its x ticks are shown
                cells[i].xaxis.set_tick_params(labelbottom=True)
        handles, labels = cells[0].get_legend_handles_labels()
        if spare:
            cells[n].legend(handles, labels, fontsize=7, loc="center")
        else:
            cells[ncols - 1].legend(handles, labels, fontsize=7, loc="upper left", bbox_to_anchor=(1.04, 1.0))
        fig.supxlabel(axis_label(next(a for a in sweep.axes if a[0] == x_axis)), fontsize=10)
        fig.supylabel(ylabel, fontsize=10)
        fig.suptitle(f"{clip(sweep.name, 60)}: {title} against {clip(x_axis, 40)} ({what}), "
                     f"one panel per {clip(facet, 40)}{sub}", fontsize=10)
    name = f"sweep_{metric}_vs_{x_axis}"
    paths = save_figure(fig, outdir, name)
    plt.close(fig)
    return name, paths, data, empty, empty_panels


def caveats(metric, data):
    """What a caption must add about the points drawn: intervals from two runs, and for
    the convergence time how many runs it is the mean of."""
    pts = [p for s in panel_series(data) for _, ps in s.values() for p in ps]
    out = []
    if metric == "convergence_time_s":
        converged, runs = sum(p[0] for p in pts), sum(p[5] for p in pts)
        out.append(f"{converged} of {runs} runs converged; the times are theirs")
    if any(p[0] == 2 for p in pts):
        out.append("some points rest on n = 2 runs: " + (
            "the range of two values says little about the spread" if metric in RATIOS else
            "an interval from two values (bootstrap or Wilson) says little about the spread"))
    return out


def shared_channel(db, metric_cols):
    """Whether some ok run of the sweep ran on a shared radio channel: put frames on the air
    or sensed the medium busy. (On the ideal channel the summary's channel figures are
    absent, and the sweep's metrics hold 0 for them.)"""
    for col in ("channel_frames", "channel_airtime_s", "channel_busy_fraction_mean"):
        if col in metric_cols and db.execute(
                f'SELECT 1 FROM runs WHERE status = \'ok\' AND "{col}" > 0 LIMIT 1').fetchone():
            return True
    return False


def figure_metrics(db, metric_cols):
    """The (metric, title, y label) of the figures of a sweep: METRICS, and CHANNEL_METRICS
    for a sweep on a shared radio channel, those whose columns it has."""
    out = [m for m in METRICS if m[0] in metric_cols]
    if shared_channel(db, metric_cols):
        out += [m for m in CHANNEL_METRICS
                if (all(c in metric_cols for c in RATIOS[m[0]]) if m[0] in RATIOS else m[0] in metric_cols)]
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
    from .loaders import Sweep
    sweep = Sweep.from_connection(db, results_path)  # the figures' plot_sweep takes a Sweep
    ax = sweep.axes
    metric_cols = {r[0] for r in db.execute("SELECT column_name FROM metrics")}
    metrics = figure_metrics(db, metric_cols)
    data, figs = {}, []
    for x in [a[0] for a in dimensions(ax)]:
        facet, lines, pooled = sweep_layout(sweep, x)
        for metric, title, ylabel in metrics:
            fname, paths, d, empty, empty_panels = plot(sweep, metric, x, outdir, plt)
            data[fname] = d
            caption = f"{title} against {x}" + (f", one panel per {facet}" if facet else "") + \
                (f", one line per {' and '.join(lines)}" if lines else "")
            if pooled:
                caption += f", pooled over {', '.join(pooled)}"
            if empty:
                caption += f" (empty: {empty})"
            elif empty_panels:
                caption += (f" (empty panel{'s' if len(empty_panels) > 1 else ''} "
                            f"{', '.join(f'{facet} = {shown(v)}' for v in empty_panels)}: "
                            f"{EMPTY_TEXT.get(metric, 'no run has a value')})")
            if metric in DEFINITIONS:
                caption += f"; {DEFINITIONS[metric]}"
            for note in caveats(metric, d):
                caption += f"; {note}"
            figs.append((caption, paths[0].name, paths[1].name))
    failed = db.execute("SELECT count(*) FROM runs WHERE status = 'failed'").fetchone()[0]
    overview = [("sweep", name), ("runs planned", planned), ("runs present", present), ("failed runs", failed),
                ("combinations", combos), ("seeds per combination", seeds),
                ("axes", ", ".join(f"{a[0]} ({a[1]}: {len(a[2])} values)" for a in ax))]
    table = [(m, t) for m, t, _ in metrics if m not in RATIOS]
    header = [a[0] for a in ax] + ["runs", "failed", "distinct runs"] + [f"{t} mean [95% CI]" for m, t in table]
    rows = [("__header__", header)]
    cols = ", ".join(f'"{a[0]}"' for a in ax)
    sel = ", ".join(f'"{m}_mean", "{m}_ci95_low", "{m}_ci95_high"' for m, _ in table)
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
