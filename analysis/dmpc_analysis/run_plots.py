"""Figures of one run, from its event log (run.sqlite; docs/EVENTLOG.md).

Each ``*_data`` function returns exactly what its figure plots, so that tests can check
the figures against independent SQL queries; each ``plot_*`` function draws one figure
and returns the data it drew.
"""
from collections import defaultdict

import numpy as np

from . import channel, graph, logfile, replay
from .db import save_figure
# What replay.py reads too (one shared module, so that the two do not import each other):
from .logdata import (FATE_COLORS, LEVELS, NAME_CHARS, SCHEMA_VERSION, LevelError, fate_color,  # noqa: F401
                      fate_names, field_grid, load_summary, log_level, open_log, require_level, run_info)

CONVERGENCE_PHI = 0.05  # the summary's convergence threshold (docs/SUMMARY.md)


# ---- data ----------------------------------------------------------------------------

def _per_robot(db, columns):
    """Per robot: one array per column of the trajectories view (all plant samples, in time order)."""
    out = defaultdict(lambda: tuple([] for _ in columns))
    for row in db.execute(f"SELECT robot, {', '.join(columns)} FROM trajectories ORDER BY robot, t_s"):
        for a, v in zip(out[row[0]], row[1:]):
            a.append(v)
    return {r: tuple(np.array(a) for a in v) for r, v in sorted(out.items())}


def trajectories_data(db):
    """Per robot: arrays t_s, x_m, y_m."""
    return _per_robot(db, ["t_s", "x_m", "y_m"])


def common_samples(db):
    """Sample times at which every robot has a plant sample: t_s -> {robot: (x, y, phi, th1, th2)}."""
    n = db.execute("SELECT count(*) FROM robots").fetchone()[0]
    by_t = defaultdict(dict)
    for t_ns, robot, x, y, phi, th1, th2 in db.execute(
            "SELECT t_ns, robot, x_m, y_m, phi, theta1_m_s, theta2_m_s FROM states ORDER BY t_ns, robot"):
        by_t[t_ns][robot] = (x, y, phi, th1, th2)
    return {t_ns * 1e-9: s for t_ns, s in sorted(by_t.items()) if len(s) == n}


def min_distance_data(db):
    """(t_s, min pairwise distance [m]) at the common sample times."""
    ts, ds = [], []
    for t, s in common_samples(db).items():
        p = np.array([s[r][:2] for r in sorted(s)])
        d = np.sqrt(((p[:, None, :] - p[None, :, :]) ** 2).sum(-1))
        d[np.diag_indices(len(p))] = np.inf
        ts.append(t)
        ds.append(d.min())
    return np.array(ts), np.array(ds)


def max_phi_data(db):
    """(t_s, max over robots of |phi|) at the common sample times."""
    samples = common_samples(db)
    return np.array(list(samples)), np.array([max(abs(v[2]) for v in s.values()) for s in samples.values()])


def theta_data(db):
    """Per robot: (t_s, theta1_m_s, theta2_m_s) at every plant sample (applied from then on)."""
    return _per_robot(db, ["t_s", "theta1_m_s", "theta2_m_s"])


def residuals_data(db):
    """Per cycle: (t_s, max over robots of the primal and of the dual residual after the
    robot's last completed iteration of the cycle)."""
    rows = db.execute(
        "SELECT a.cycle, min(a.t_s), max(a.primal_residual_m_s), max(a.dual_residual_m_s) FROM residuals a "
        "JOIN (SELECT cycle, robot, max(iteration) AS it FROM residuals GROUP BY cycle, robot) l "
        "ON l.cycle = a.cycle AND l.robot = a.robot AND l.it = a.iteration GROUP BY a.cycle ORDER BY a.cycle").fetchall()
    a = np.array(rows, dtype=float) if rows else np.zeros((0, 4))
    return a[:, 1], a[:, 2], a[:, 3]


def cycle_starts_ns(db):
    """{cycle: start time [ns]} from the cycle.begin records (logged at every level but
    summary): cycle * dt, with dt read from their times as the view robot_cycles does, or the
    earliest cycle.begin time if the log has one cycle only."""
    begins = dict(db.execute("SELECT a, min(t_ns) FROM records WHERE kind = 'cycle.begin' GROUP BY a").fetchall())
    if len(begins) < 2:
        return begins
    lo, hi = min(begins), max(begins)
    dt = (begins[hi] - begins[lo]) // (hi - lo)
    return {c: c * dt for c in begins}


def fates_data(db, bin_s=1.0):
    """Receiver decisions per fate per bin of `bin_s` seconds (by decision time; at level
    states, whose messages are counted per cycle, by their cycle's start time):
    (bin starts [s], {fate: counts})."""
    if require_level(db, "states", "the message fates figure") == "full":
        rows = db.execute(
            "SELECT CAST(t_ns / ? AS INTEGER) AS b, fate, count(*) FROM messages WHERE dst IS NOT NULL "
            "GROUP BY b, fate ORDER BY b", (bin_s * 1e9,)).fetchall()
    else:
        start = cycle_starts_ns(db)
        per = defaultdict(int)
        for cycle, fate, n in db.execute(
                "SELECT m.cycle, f.name, sum(m.messages) FROM message_counts m JOIN fates f ON f.fate = m.fate "
                "GROUP BY m.cycle, f.name"):
            if cycle in start:
                per[(int(start[cycle] // (bin_s * 1e9)), fate)] += n
        rows = [(b, fate, n) for (b, fate), n in sorted(per.items())]
    nb = (max(r[0] for r in rows) + 1) if rows else 0
    counts = {}
    for b, fate, n in rows:
        counts.setdefault(fate, np.zeros(nb))[b] = n
    # in the order of the log's fates table (by code), then any name it does not list
    order = list(fate_names(db).values())
    fates = [f for f in order if f in counts] + sorted(f for f in counts if f not in order)
    return np.arange(nb) * bin_s, {f: counts[f] for f in fates}


def beacon_edges(db):
    """The communication graph per MPC cycle: {cycle: start time [ns]} of the cycles that
    sent beacons, and {cycle: set of undirected edges (i, j), i < j} with a beacon of that
    cycle delivered from i to j or from j to i. From the messages at level full, from
    message_counts at level states (start: the cycle's start, cycle_starts_ns)."""
    beacon = db.execute("SELECT kind FROM message_kinds WHERE name = 'beacon'").fetchone()
    edges = defaultdict(set)
    if beacon is None:
        return {}, edges
    if require_level(db, "states", "the communication graph") == "full":
        rows = db.execute(
            "SELECT DISTINCT cycle, src, dst FROM messages WHERE dst IS NOT NULL AND fate = 'delivered' AND kind = ?",
            (beacon[0],)).fetchall()
        start = dict(db.execute(
            "SELECT cycle, min(t_sent_ns) FROM messages WHERE dst IS NULL AND kind = ? GROUP BY cycle",
            (beacon[0],)).fetchall())
    else:
        rows = db.execute(
            "SELECT DISTINCT m.cycle, m.src, m.dst FROM message_counts m JOIN fates f ON f.fate = m.fate "
            "WHERE m.kind = ? AND f.name = 'delivered' AND m.dst IS NOT NULL", (beacon[0],)).fetchall()
        begins = cycle_starts_ns(db)
        start = {c: begins.get(c, 0) for (c,) in db.execute(
            "SELECT DISTINCT cycle FROM message_counts WHERE kind = ? AND fate IS NULL", (beacon[0],))}
    for cycle, i, j in rows:
        edges[cycle].add((min(i, j), max(i, j)))
    return start, edges


# Above LAMBDA2_ALL_MAX robots, lambda_2 is computed for at most LAMBDA2_GRAPHS of the
# run's distinct graphs (the changes of the edge set, evenly spaced; NaN from the other
# changes on), so that a report stays within a minute at 1000 robots on any network
# (docs/EVENTLOG.md, "Log levels"); graph.algebraic_connectivity gives any other on demand.
LAMBDA2_ALL_MAX = 200
LAMBDA2_GRAPHS = 60


def graph_data(db):
    """The communication graph per MPC cycle (beacon_edges). Returns (cycle start t_s per
    cycle, edge count, algebraic connectivity lambda_2 of the graph Laplacian, edge sets).
    lambda_2 comes from graph.algebraic_connectivity (sparse Lanczos, within 1e-10 of the
    exact value), warm-started from the previous graph's Fiedler vector, once per change
    of the edge set (see LAMBDA2_GRAPHS above LAMBDA2_ALL_MAX robots)."""
    n = db.execute("SELECT count(*) FROM robots").fetchone()[0]
    start, edges = beacon_edges(db)
    if n == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0), []
    cycles = sorted(start)
    es = [sorted(edges[c]) for c in cycles]
    changes = [k for k in range(len(es)) if k == 0 or es[k] != es[k - 1]]
    computed = set(changes)
    if n > LAMBDA2_ALL_MAX and len(changes) > LAMBDA2_GRAPHS:
        computed = {changes[round(q * (len(changes) - 1) / (LAMBDA2_GRAPHS - 1))] for q in range(LAMBDA2_GRAPHS)}
    l2, lam, fiedler = [], 0.0, None
    for k, e in enumerate(es):
        if k in computed:
            lam, vec = graph.algebraic_connectivity(n, e, start=fiedler)
            fiedler = vec if vec is not None else fiedler
        elif k == 0 or es[k] != es[k - 1]:
            lam = float("nan")
        l2.append(lam)
    return (np.array([start[c] * 1e-9 for c in cycles]), np.array([len(e) for e in es]), np.array(l2), es)


def fault_times(db):
    """The scripted faults of the run (the topology table: link_down, node_crash, partition,
    heal, ...), as [(t_s, label)] in time order."""
    out = []
    for t_ns, kind, a, b in db.execute("SELECT t_ns, kind, a, b FROM topology ORDER BY t_ns, event_seq"):
        who = "" if kind in ("partition", "heal") else f" {a}" if kind.startswith("node") else f" {a}-{b}"
        out.append((t_ns * 1e-9, logfile.clip(f"{kind}{who}", 30)))
    return out


def component_counts(n, edge_sets):
    """The number of connected components of each graph (graph.components): 1 when the
    team is connected."""
    return np.array([graph.components(n, e)[1] for e in edge_sets], dtype=np.int64)


# ---- figures -------------------------------------------------------------------------

def mark_faults(axes, faults, legend=True):
    """A dotted vertical line at each fault time on each time axis, its label at the top
    of the first, and one legend entry."""
    for k, ax in enumerate(axes):
        for t, label in faults:
            ax.axvline(t, color="#6a1b9a", ls=":", lw=1.2, zorder=1)
            if k == 0:
                ax.annotate(label, (t, 1.0), xycoords=("data", "axes fraction"), xytext=(2, -2),
                            textcoords="offset points", fontsize=7, color="#6a1b9a", va="top", rotation=90)
    if faults and legend:
        axes[0].plot([], [], color="#6a1b9a", ls=":", lw=1.2, label="fault (topology)")


def _title(info, what):
    return f"{what}: {info['scenario']} (seed {info['seed']})"


# Robots' lines differ in colour, line style and marker, so that paths lying on top of one
# another (all robots end on the curve) stay distinguishable in print and for colour-blind readers.
LINE_STYLES = ["-", "--", "-.", ":"]
MARKERS = ["o", "s", "^", "v", "D", "P", "X", "*", "<", ">"]



def line_style(k, colors):
    """(colour, line style, marker) of the k-th line."""
    return colors[k % len(colors)], LINE_STYLES[(k // len(colors) + k) % len(LINE_STYLES)], MARKERS[k % len(MARKERS)]


def log_limits(*arrays, quantile=1.0):
    """Limits of a log axis over the meaningful range of the data: from the `quantile`
    percent quantile of the positive finite values (so that a few values at or near zero,
    e.g. a residual that is exactly 0 once, do not stretch the axis over ten decades) to
    the maximum, each rounded out to a decade. (None, None) if nothing is positive."""
    v = np.concatenate([np.asarray(a, dtype=float).ravel() for a in arrays]) if arrays else np.zeros(0)
    v = v[np.isfinite(v) & (v > 0)]
    if not len(v):
        return None, None
    lo = 10.0 ** np.floor(np.log10(np.percentile(v, quantile)))
    hi = 10.0 ** np.ceil(np.log10(v.max()))
    return lo, (hi if hi > lo else lo * 10)


def plot_log_clipped(ax, t, y, lo, **kw):
    """A line on a log axis whose values below `lo` are drawn at `lo`, with a marker at each
    clipped sample, so that they are visible as "below the axis" rather than off the plot."""
    y = np.asarray(y, dtype=float)
    line, = ax.semilogy(t, np.maximum(y, lo), **kw)
    below = np.isfinite(y) & (y < lo)
    if below.any():
        ax.plot(np.asarray(t)[below], np.full(below.sum(), lo), "v", color=line.get_color(), ms=5, clip_on=False)
    return below


# ---- figures on a Run, into the caller's axes ------------------------------------------
#
# Each plot_* takes a Run (loaders.load_run) and draws into `ax`: one Axes, or for a
# figure of several panels (message fates 2, communication graph 3, channel 2) a sequence
# of Axes, of which it fills the first panels it is given. With ax=None it makes a figure
# of its own (matplotlib.pyplot) with every panel. It returns what it drew into. The data
# come from the *_data functions above, computed once per Run (Run.figure_data), and the
# report draws its figures with these same functions (report() below).

def _run_of(run):
    """A Run: the one given, or load_run(path) for a path."""
    from .loaders import Run
    return run if isinstance(run, Run) else Run(run)


def _axes_for(ax, panels=1, figsize=(7.5, 3.6), **kw):
    """(the Axes to draw into as a list, what to return): ax itself, or a new figure."""
    if ax is None:
        import matplotlib.pyplot as plt
        _, ax = plt.subplots(panels, 1, figsize=figsize, squeeze=False, **kw)
        ax = ax[:, 0] if panels > 1 else ax[0, 0]
    if hasattr(ax, "plot"):  # one Axes
        return [ax], ax
    return list(ax), ax


def _colors():
    import matplotlib
    return matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]


def _faults(run):
    return run.figure_data("faults", fault_times)


def _time_axes(ax, run, ylabel, legend_outside=False):
    """A figure over time: the run's faults marked, t [s] and ylabel, the legend."""
    mark_faults([ax], _faults(run))
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    if legend_outside:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    else:
        ax.legend(fontsize=8)


def plot_trajectories(run, ax=None):
    """The robots' paths (each with its colour, line style and markers), the curve φ = 0
    over them (the log's field_grid), start positions and the safety circles (radius r) at
    the end: the paper's Fig. 3. x [m], y [m], equal aspect."""
    from matplotlib.patches import Circle
    run = _run_of(run)
    (ax,), out = _axes_for(ax, figsize=(6.4, 6.0))
    traj = run.figure_data("trajectories", trajectories_data)
    grid = run.figure_data("field_grid", field_grid)
    r = run.figure_data("info", run_info)["radius_m"]
    colors = _colors()
    for k, (robot, (t, x, y)) in enumerate(traj.items()):
        c, ls, mk = line_style(k, colors)
        every = max(1, len(x) // 8)
        ax.plot(x, y, ls=ls, color=c, lw=1, alpha=0.85, marker=mk, ms=4, mfc="none",
                markevery=(k * every // max(1, len(traj)), every), label=f"robot {robot}", zorder=2)
        ax.plot(x[0], y[0], "o", color=c, ms=5, zorder=3)
        ax.add_patch(Circle((x[-1], y[-1]), r, fill=False, color=c, lw=1, zorder=3))
    if grid is not None:  # on top of the paths, with a white halo
        ax.contour(grid[0], grid[1], grid[2], levels=[0.0], colors="w", linewidths=3.5, zorder=4)
        ax.contour(grid[0], grid[1], grid[2], levels=[0.0], colors="k", linewidths=1.4, zorder=5)
        ax.plot([], [], "k-", lw=1.4, label="curve φ(x) = 0")
    ax.plot([], [], "o", color="gray", ms=5, label="start")
    ax.plot([], [], "o", mfc="none", color="gray", ms=9, label=f"end, with safety circle r = {r:g} m")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    return out


def plot_theta(run, ax=None):
    """θ1 solid and θ2 dashed per robot over time, as applied (stepwise), in m/s: Fig. 4."""
    run = _run_of(run)
    (ax,), out = _axes_for(ax, figsize=(7.5, 4.0))
    th = run.figure_data("theta", theta_data)
    colors = _colors()
    for k, (robot, (t, a, b)) in enumerate(th.items()):
        c, _, mk = line_style(k, colors)
        every = max(1, len(t) // 10)
        off = k * every // max(1, len(th))
        ax.step(t, a, where="post", color=c, lw=1, ls="-")
        ax.step(t, b, where="post", color=c, lw=1, ls="--")
        ax.plot(t[off::every], a[off::every], mk, color=c, ms=4, mfc="none", ls="none")
        ax.plot(t[off::every], b[off::every], mk, color=c, ms=4, mfc="none", ls="none")
        ax.plot([], [], ls="-", marker=mk, mfc="none", ms=4, color=c, lw=1, label=f"robot {robot}")
    ax.plot([], [], "k-", lw=1, label="θ1 (solid)")
    ax.plot([], [], "k--", lw=1, label="θ2 (dashed)")
    _time_axes(ax, run, "θ [m/s]", legend_outside=True)
    return out


def plot_min_distance(run, ax=None):
    """The minimum pairwise distance over time [m] (at the samples every robot has), with
    the 2r line below which two robots collide."""
    run = _run_of(run)
    (ax,), out = _axes_for(ax)
    t, d = run.figure_data("min_distance", min_distance_data)
    r = run.figure_data("info", run_info)["radius_m"]
    ax.plot(t, d, lw=1.2, label="min pairwise distance")
    ax.axhline(2 * r, color="r", ls="--", lw=1, label=f"2r = {2 * r:g} m (collision below)")
    _time_axes(ax, run, "distance [m]")
    return out


def plot_max_phi(run, ax=None):
    """max over robots of |φ| over time (log scale), with the convergence threshold."""
    run = _run_of(run)
    (ax,), out = _axes_for(ax)
    t, m = run.figure_data("max_phi", max_phi_data)
    lo, hi = log_limits(m, [CONVERGENCE_PHI])
    if lo is not None:
        plot_log_clipped(ax, t, m, lo, lw=1.2, label="max over robots of |φ(x_i)|")
        ax.set_ylim(lo, hi)
    ax.axhline(CONVERGENCE_PHI, color="gray", ls=":", lw=1, label=f"convergence threshold {CONVERGENCE_PHI:g}")
    _time_axes(ax, run, "max |φ| (curve units)")
    return out


def plot_residuals(run, ax=None):
    """Per MPC step, the largest primal and dual ADMM residual over robots after their last
    iteration [m/s] (log scale; values below the axis drawn on it with ▽)."""
    run = _run_of(run)
    (ax,), out = _axes_for(ax)
    t, p, d = run.figure_data("residuals", residuals_data)
    lo, hi = log_limits(p, d)
    clipped = 0
    if lo is not None:
        clipped += plot_log_clipped(ax, t, p, lo, lw=1, label="primal residual (max over robots)").sum()
        clipped += plot_log_clipped(ax, t, d, lo, lw=1, ls="--", label="dual residual (max over robots)").sum()
        ax.set_ylim(lo, hi)
    if clipped:
        ax.plot([], [], "v", color="gray", ms=5, label=f"below the axis ({clipped} steps)")
    _time_axes(ax, run, "residual after the last ADMM iteration [m/s]")
    return out


def plot_fates(run, ax=None):
    """Receiver decisions per second: delivered and lost stacked by cause (every fate of
    the log's fates table, in code order) in the first Axes; out_of_range (a receiver
    beyond the range: not a loss) in the second, if given (ax=None: both panels)."""
    run = _run_of(run)
    axs, out = _axes_for(ax, 2, figsize=(7.5, 5.0), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    t, counts = run.figure_data("message_fates", fates_data)
    offered = {f: v for f, v in counts.items() if f != "out_of_range"}
    a1 = axs[0]
    if offered:
        a1.stackplot(t, *offered.values(), labels=list(offered), step="post",
                     colors=[fate_color(f, run.db) for f in offered])
    mark_faults(axs[:2], _faults(run))
    a1.set_ylabel("decisions per second")
    a1.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    if len(axs) > 1:
        a2 = axs[1]
        if "out_of_range" in counts:
            a2.step(t, counts["out_of_range"], where="post", color=FATE_COLORS["out_of_range"], lw=1.2,
                    label="out_of_range (not a loss)")
            a2.fill_between(t, counts["out_of_range"], step="post", color=FATE_COLORS["out_of_range"], alpha=0.3, lw=0)
            a2.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
        a2.set_ylabel("out of range\nper second")
    axs[min(1, len(axs) - 1)].set_xlabel("t [s] (1 s bins)")
    return out


def plot_comm_graph(run, ax=None):
    """The communication graph per MPC step (an edge when a beacon got through either
    way): edge count, then (in the second and third Axes, if given) the algebraic
    connectivity λ₂ of its Laplacian and the number of connected components."""
    run = _run_of(run)
    axs, out = _axes_for(ax, 3, figsize=(7.5, 6.4), sharex=True)
    t, ne, l2, edges = run.figure_data("comm_graph", graph_data)
    mark_faults(axs[:3], _faults(run))
    axs[0].step(t, ne, where="post", lw=1, label="edges (beacon delivered either way)")
    axs[0].set_ylabel("edges")
    if len(axs) > 1:
        axs[1].step(t, l2, where="post", lw=1, color="C1", label="algebraic connectivity λ₂")
        axs[1].set_ylabel("λ₂ of the Laplacian")
    if len(axs) > 2:
        comps = component_counts(run.robot_count, edges)
        axs[2].step(t, comps, where="post", lw=1, color="C2",
                    label=f"connected components (1: connected; most {comps.max() if len(comps) else 0})")
        axs[2].set_ylabel("components")
    for a in axs[:3]:
        a.legend(fontsize=8)
    axs[min(2, len(axs) - 1)].set_xlabel("t [s]")
    return out


def plot_channel(run, ax=None):
    """The shared radio channel per MPC cycle (channel.channel_data), in %: the share of
    the cycle the medium was sensed busy (mean over robots, min-max band) in the first
    Axes; the collision loss (collision + preamble_missed, of the air-decided decisions;
    half-duplex loss dashed) in the second, if given. Empty for the ideal channel."""
    run = _run_of(run)
    axs, out = _axes_for(ax, 2, figsize=(7.5, 5.0), sharex=True)
    d = run.figure_data("channel", channel.channel_data)
    _, t, mean, lo, hi = d["busy"]
    _, tl, coll, half, _ = d["loss"]
    mark_faults(axs[:2], _faults(run))

    def steps(x, *ys):  # each value held over its whole cycle, the last one too
        return (np.append(x, x[-1] + d["dt_s"]),) + tuple(np.append(y, y[-1]) for y in ys)

    a1 = axs[0]
    if len(t):
        te, lo, hi, mean = steps(t, lo, hi, mean)
        a1.fill_between(te, 100 * lo, 100 * hi, step="post", color="#138d90", alpha=0.25, lw=0,
                        label="min to max over robots")
        a1.step(te, 100 * mean, where="post", color="#0b5d5f", lw=1.2, label="mean over robots")
    a1.set_ylabel("medium sensed busy\n[% of the cycle]")
    a1.set_ylim(bottom=0)
    a1.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    if len(axs) > 1:
        a2 = axs[1]
        if len(tl):
            tl, coll, half = steps(tl, coll, half)
            a2.step(tl, 100 * coll, where="post", color="#c2185b", lw=1.2,
                    label=f"collision loss (collision + preamble_missed; run {100 * d['collision_loss']:.2f} %)")
            a2.step(tl, 100 * half, where="post", color="#5e35b1", lw=1, ls="--",
                    label=f"half-duplex loss (run {100 * d['half_duplex_loss']:.2f} %)")
        a2.set_ylabel("lost to the traffic\n[% of air-decided]")
        a2.set_ylim(bottom=0)
        a2.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    axs[min(1, len(axs) - 1)].set_xlabel(f"t [s] (MPC cycles of {d['dt_s']:g} s, messages by their cycle)")
    return out


# The report's figures: (name, caption, plot function). Each figure's data (what the report
# returns for it) is Run.figure_data(name, FIGURE_DATA[name]).
FIGURES = [
    ("trajectories", "Trajectories, the curve, start positions and safety circles at the end", plot_trajectories),
    ("theta", "θ1 (solid) and θ2 (dashed) over time", plot_theta),
    ("min_distance", "Minimum pairwise distance, with the 2r line", plot_min_distance),
    ("max_phi", "max |φ| over time", plot_max_phi),
    ("residuals", "ADMM primal and dual residuals (log scale)", plot_residuals),
    ("message_fates", "Message fates over time: delivered and lost, stacked by cause; out of range (not a loss) apart",
     plot_fates),
    ("comm_graph", "Communication graph: edges, algebraic connectivity λ₂ and connected components", plot_comm_graph),
]
# Drawn only for a log with channel records (a run on a shared radio channel; channel.has_channel).
CHANNEL_FIGURE = ("channel", "Shared radio channel per MPC cycle: busy fraction (mean over robots, min-max band) and "
                             "collision loss (collision + preamble_missed, of the air-decided decisions)", plot_channel)
_ALL_FIGURES = {f[0]: f for f in FIGURES + [CHANNEL_FIGURE]}
# How the report lays each figure out: (title, figure size, panels, plt.subplots options).
FIGURE_LAYOUT = {
    "trajectories": ("Trajectories", (6.4, 6.0), 1, {}),
    "theta": ("Applied parameters θ1 and θ2", (7.5, 4.0), 1, {}),
    "min_distance": ("Minimum distance between robots", (7.5, 3.6), 1, {}),
    "max_phi": ("Distance to the curve", (7.5, 3.6), 1, {}),
    "residuals": ("ADMM residuals per MPC step", (7.5, 3.6), 1, {}),
    "message_fates": ("Message fates: delivered and lost (by cause)", (7.5, 5.0), 2,
                      {"sharex": True, "gridspec_kw": {"height_ratios": [2, 1]}}),
    "comm_graph": ("Communication graph per MPC step", (7.5, 6.4), 3, {"sharex": True}),
    "channel": ("Shared radio channel per MPC step", (7.5, 5.0), 2, {"sharex": True}),
}
# The data each figure plots, by figure name (Run.figure_data keys).
FIGURE_DATA = {"trajectories": trajectories_data, "theta": theta_data, "min_distance": min_distance_data,
               "max_phi": max_phi_data, "residuals": residuals_data, "message_fates": fates_data,
               "comm_graph": graph_data, "channel": channel.channel_data}


def write_figure(run, name, outdir, plt=None):
    """Draws the report's figure `name` (FIGURES, CHANNEL_FIGURE) of a Run with its plot
    function, titles it, and saves it as outdir/name.png and .svg: (paths, its data)."""
    if plt is None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    fn = _ALL_FIGURES[name][2]
    title, size, panels, kw = FIGURE_LAYOUT[name]
    fig, axs = plt.subplots(panels, 1, figsize=size, squeeze=False, **kw)
    axs = list(axs[:, 0])
    try:
        fn(run, ax=axs if panels > 1 else axs[0])
        axs[0].set_title(_title(run.figure_data("info", run_info), title))
        paths = save_figure(fig, outdir, name)
    finally:
        plt.close(fig)
    return paths, run.figure_data(name, FIGURE_DATA[name])


def summary_rows(info):
    s = info["summary"] or {}
    rows = [("scenario", info["scenario"]), ("seed", info["seed"]), ("status", info["status"]),
            ("robots", info["robots"]), ("events", info["events"]), ("fingerprint", info["fingerprint"])]

    def g(*keys):
        v = s
        for k in keys:
            if not isinstance(v, dict) or k not in v:
                return None
            v = v[k]
        return v

    for label, keys in [("simulated time [s]", ("sim_time_s",)), ("min distance [m]", ("min_distance_m",)),
                        ("colliding pairs", ("collisions",)), ("first collision [s]", ("first_collision_t_s",)),
                        ("final max |φ|", ("final_max_abs_phi",)), ("convergence time [s]", ("convergence_time_s",)),
                        ("broadcasts", ("messages", "sent")), ("deliveries", ("messages", "delivered")),
                        ("out of range (not counted as lost)", ("messages", "dropped", "out_of_range")),
                        ("ADMM iterations per step", ("admm", "iterations_per_cycle_mean")),
                        ("robot-cycles cut short by a solve overrun", ("cycle_ends", "solve_overrun")),
                        ("robot-cycles cut short by an exhausted waiting window", ("cycle_ends", "window_exhausted")),
                        ("final primal residual, mean", ("admm", "primal_residual", "mean"))]:
        if s:
            v = g(*keys)
            rows.append((label, "none" if v is None else (f"{v:.6g}" if isinstance(v, float) else v)))
            if keys == ("messages", "delivered") and isinstance(g("messages", "dropped"), dict):
                lost = {k: n for k, n in g("messages", "dropped").items() if k != "out_of_range" and n}
                rows.append(("lost (by cause)", f"{sum(lost.values())}" + (
                    " (" + ", ".join(f"{k} {n}" for k, n in lost.items()) + ")" if lost else "")))
                # beside the losses: delivered, but after the robot had left the message's cycle
                stale = g("messages", "stale")
                rows.append(("stale (delivered after their waiting window, thrown away)",
                             "none" if stale is None else stale))
    rows += channel_rows(s)
    return rows


def channel_rows(s):
    """The summary's channel figures (docs/SUMMARY.md), for a run on a shared radio channel."""
    c = s.get("channel") if isinstance(s, dict) else None
    if not isinstance(c, dict):
        return []

    def pct(v):
        return f"{100 * v:.3g} %" if isinstance(v, (int, float)) and not isinstance(v, bool) else "none"

    return [("channel (MAC, PHY)", ", ".join(str(c[k]) for k in ("mac", "phy") if c.get(k) is not None) or "none"),
            ("channel busy fraction (mean over robots)", pct(c.get("busy_fraction_mean"))),
            ("collision loss (collision + preamble_missed, of the air-decided decisions)", pct(c.get("collision_loss"))),
            ("half-duplex loss", pct(c.get("half_duplex_loss"))),
            ("frames on the air", "none" if c.get("frames") is None else c["frames"])]


def per_robot_rows(info):
    """The summary's per-robot results (docs/SUMMARY.md), as a table with a header row."""
    per = (info["summary"] or {}).get("per_robot") or []
    keys = sorted({k for r in per for k in r}, key=lambda k: (k != "robot", k))
    return [("__header__", keys)] + [tuple("none" if r.get(k) is None else r[k] for k in keys) for r in per] if per else []


def report(path, outdir, replay_mode="auto", replay_budget=None):
    """Writes every figure (PNG and SVG), replay.html (docs/VIEWER.md) and index.html into
    outdir; returns {name: data}. A figure or page that the log's level (docs/EVENTLOG.md,
    "Log levels") cannot serve is left out, with a note in index.html saying which level it
    needs: every figure needs level states or full, and replay.html's message detail full.
    What is refused (another schema version, replay_mode detail for a log of level states)
    is refused before anything is written."""
    db = open_log(path)
    try:
        return _report(db, path, outdir, replay_mode, replay_budget)
    finally:
        db.close()


def _report(db, path, outdir, replay_mode, replay_budget):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from . import html

    info = run_info(db)
    if replay_mode == "detail" and info["level"] != "summary":
        require_level(db, "full", "replay.html's message detail (replay mode 'detail')")
    outdir.mkdir(parents=True, exist_ok=True)
    data, figs, notes = {}, [], []
    from .loaders import Run
    run = Run.from_connection(db, path)  # the figures' plot functions take a Run (closed by report())
    for name, caption, _ in FIGURES:
        try:
            require_level(db, "states", f"the figure {name}")
            paths, d = write_figure(run, name, outdir, plt)
        except LevelError as e:
            notes.append((name, f"not drawn: {e}"))
            continue
        data[name] = d
        figs.append((caption, paths[0].name, paths[1].name))
    if channel.has_channel(db):  # nothing for a log of the ideal channel
        name, caption, _ = CHANNEL_FIGURE
        paths, data[name] = write_figure(run, name, outdir, plt)
        figs.append((caption, paths[0].name, paths[1].name))
    elif isinstance((info["summary"] or {}).get("channel"), dict):  # a channel run whose log kept no records
        try:
            require_level(db, "states", f"the figure {CHANNEL_FIGURE[0]}")
        except LevelError as e:
            notes.append((CHANNEL_FIGURE[0], f"not drawn: {e}"))
    links = []
    try:
        size, mode = replay.write_replay(db, outdir / "replay.html", replay_mode, replay_budget or replay.BUDGET_BYTES)
        data["replay"] = (size, mode)
        links.append(("replay.html", f"Interactive replay ({mode} mode, {size / 1e6:.1f} MB)"))
    except LevelError as e:
        if replay_mode == "detail" and info["level"] != "summary":
            raise
        notes.append(("replay.html", f"not written: {e}"))
    tables = [("Summary", summary_rows(info) + [("log level", info["level"])])]
    if notes:
        tables.append((f"Not in this report (log level {info['level']})", notes))
    if info["level"] == "summary" and per_robot_rows(info):
        tables.append(("Per robot", per_robot_rows(info)))
    html.write_index(outdir / "index.html", f"dmpcsim run report: {info['scenario']} (seed {info['seed']})",
                     tables, figs, source=str(path), links=links)
    data["notes"] = notes
    return data
