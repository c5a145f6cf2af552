"""replay.html: an interactive replay of one run, made from its event log alone.

One self-contained HTML file (the page, its script and the data inline; no network), so
it opens from file:// on an offline machine. The data are typed arrays, base64-encoded,
in one JSON object; docs/VIEWER.md describes the encoding, the size budget and what the
aggregated mode keeps. Everything comes from the log's tables and views
(docs/EVENTLOG.md): robots, field_grid, states, admm, records, messages; and, for a run
on a shared radio channel, its records channel.sample and air.frame (channel.py).
"""
import base64
import html
import json
import pathlib
from collections import defaultdict

import numpy as np

from . import channel
from .logdata import fate_color, fate_names, field_grid, kind_names, open_log, require_level, run_info

HERE = pathlib.Path(__file__).resolve().parent
# The viewer's script, in files (viewer/, each a part of the page: data and model, view,
# timeline, robot panel, sequence chart, page and API), inlined in this order into one
# strict function scope of replay.html, which stays one self-contained file (file://, no
# module loading, which browsers refuse from file:// anyway).
VIEWER_SCRIPTS = ["data.js", "channel.js", "view.js", "timeline.js", "panel.js", "sequence.js", "page.js"]


def viewer_script():
    """The viewer's JavaScript, as replay.html inlines it."""
    parts = [(HERE / "viewer" / f).read_text(encoding="utf-8") for f in VIEWER_SCRIPTS]
    return ("// dmpcsim replay viewer (plain JS, no libraries): analysis/dmpc_analysis/viewer/*.js; data: the\n"
            "// JSON in #replay-data, written by analysis/dmpc_analysis/replay.py; docs/VIEWER.md.\n"
            "(function () {\n  'use strict';\n" + "\n".join(parts) + "})();\n")


# The page without its data: the template and the script, and a margin for the title.
TEMPLATE_BYTES = len((HERE / "replay.html").read_bytes()) + len(viewer_script().encode("utf-8")) + 1024
# The default budget for replay.html, in bytes (docs/VIEWER.md). Above it the message
# detail is replaced by aggregates per MPC cycle and directed edge.
BUDGET_BYTES = 5_000_000
NEAR_MISS_FACTOR = 1.1  # a near miss: 2r <= distance < 1.1 * 2r (a collision: below 2r)
OUT_OF_RANGE = 1         # fates code 1 (logfile.check_values requires it): not a loss


def dense_names(names):
    """{code: name} as a list indexed by code (a gap: 'code_<k>')."""
    return [names.get(k, f"code_{k}") for k in range(max(names, default=-1) + 1)]


def _b64(a):
    return base64.b64encode(np.ascontiguousarray(a).tobytes()).decode("ascii")


def enc(a, dtype):
    """An array as {"t": type, "b": base64 of its little-endian bytes[, "o": offset, "s": scale]}.
    Types: f8, f4, i4, u4, u2, u1; q2 is Uint16 quantization (value = o + s * q, NaN as 65535)."""
    a = np.asarray(a)
    if dtype == "q2":
        f = a.astype(np.float64)
        ok = np.isfinite(f)
        lo = float(f[ok].min()) if ok.any() else 0.0
        hi = float(f[ok].max()) if ok.any() else 0.0
        s = (hi - lo) / 65534 if hi > lo else 1.0
        q = np.full(f.shape, 65535, dtype="<u2")
        q[ok] = np.round((f[ok] - lo) / s).astype("<u2")
        return {"t": "q2", "b": _b64(q), "o": lo, "s": s}
    return {"t": dtype, "b": _b64(a.astype("<" + dtype))}


def _curve(grid):
    """The curve phi = 0 as polylines [[x0, y0, x1, y1, ...], ...] from the logged grid."""
    if grid is None:
        return []
    x, y, phi = grid
    try:
        import contourpy
        lines = contourpy.contour_generator(x, y, phi).lines(0.0)
    except ImportError:  # older matplotlib: its own contour code
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots()
        lines = ax.contour(x, y, phi, levels=[0.0]).allsegs[0]
        plt.close(fig)
    return [[round(float(v), 5) for v in np.asarray(seg).ravel()] for seg in lines if len(seg) > 1]


def _states(db, n):
    """Sample times (s) and dense [sample, robot] arrays x, y, theta1, theta2, phi; a robot
    without a sample at a time holds its previous one (NaN before its first)."""
    rows = db.execute("SELECT t_ns, robot, x_m, y_m, theta1_m_s, theta2_m_s, phi FROM states ORDER BY t_ns, robot").fetchall()
    times = sorted({r[0] for r in rows})
    idx = {t: k for k, t in enumerate(times)}
    cols = np.full((5, len(times), n), np.nan)
    for t, robot, *v in rows:
        cols[:, idx[t], robot] = [np.nan if a is None else a for a in v]
    for k in range(1, len(times)):  # hold
        m = np.isnan(cols[0, k])
        cols[:, k, m] = cols[:, k - 1, m]
    return np.array(times, dtype=np.int64), cols


def _proximity(times, x, y, radius):
    """Collisions and near misses at the sample times: (sample index, i, j, distance) for
    every pair i < j closer than NEAR_MISS_FACTOR * 2r (distance matrices in blocks of rows)."""
    out = []
    lim = NEAR_MISS_FACTOR * 2 * radius
    n = x.shape[1]
    block = max(1, 2_000_000 // max(1, n))
    for k in range(len(times)):
        px, py = x[k], y[k]
        for a0 in range(0, n, block):
            rows = slice(a0, min(n, a0 + block))
            d = np.hypot(px[rows, None] - px[None, :], py[rows, None] - py[None, :])
            i, j = np.nonzero(d < lim)
            i += a0
            keep = i < j
            out.extend(zip([k] * int(keep.sum()), i[keep].tolist(), j[keep].tolist(), d[i[keep] - a0, j[keep]].tolist()))
    out.sort()
    return out


def _kept_samples(times_ns, kept_t_ns):
    """The indices of the last sample at or before each kept cycle's start (or the first)."""
    return np.unique(np.maximum(0, np.searchsorted(times_ns, np.asarray(kept_t_ns, dtype=np.int64), side="right") - 1))


def _prox_arrays(prox, ks):
    """The collisions and near misses at the kept samples `ks`, renumbered."""
    where = {int(k): q for q, k in enumerate(ks)}
    rows = [(where[p[0]],) + tuple(p[1:]) for p in prox if p[0] in where]
    return {"k": enc([p[0] for p in rows], "u4"), "i": enc([p[1] for p in rows], "u2"),
            "j": enc([p[2] for p in rows], "u2"), "d": enc([p[3] for p in rows], "f4")}


def _messages(db, cycle_index):
    """Broadcasts in (cycle, send order), each with its receiver decisions in record order.
    Returns (broadcast columns, decision columns, orphan decision count)."""
    fate_code = {name: code for code, name in fate_names(db).items()}
    bc = defaultdict(list)
    dec = defaultdict(list)
    orphans = 0
    current = None
    for seq, t_ns, mid, kind, src, dst, cycle, it, fate, delay_s in db.execute(
            "SELECT event_seq, t_ns, id, kind, src, dst, cycle, iteration, fate, delay_s FROM messages "
            "ORDER BY cycle, id, dst IS NOT NULL, event_seq"):
        if dst is None:
            if cycle not in cycle_index:
                current = None
                continue
            current = mid
            bc["cycle"].append(cycle_index[cycle])
            bc["kind"].append(kind)
            bc["iter"].append(it)
            bc["src"].append(src)
            bc["t"].append(t_ns)
            bc["ndec"].append(0)
            continue
        if current != mid:
            orphans += 1
            continue
        bc["ndec"][-1] += 1
        dec["dst"].append(dst)
        dec["fate"].append(fate_code[fate])  # messages joins the fates table: every name has a code
        dec["delay"].append(np.nan if delay_s is None else delay_s)
    return bc, dec, orphans


def _counts(counts):
    """Decision counts in the smallest unsigned type that holds the largest: pooled over
    many cycles they pass 255, and a saturated count would bias what the viewer shows."""
    counts = np.asarray(counts, dtype=np.int64).ravel()
    top = int(counts.max()) if counts.size else 0
    return enc(counts, "u1" if top <= 0xFF else "u2" if top <= 0xFFFF else "u4")


def _aggregate(bc, dec, kept, n, nf):
    """Per kept cycle and directed edge (src, dst): decision counts per fate code, over the cycles from that kept cycle up to the next one, for the edges with at
    least one decision other than out_of_range; and the out_of_range count per kept cycle.
    `kept`: the indices of the kept cycles, ascending, starting at 0; `nf`: the number of
    fate codes (the fates table's largest + 1)."""
    ndec = np.asarray(bc["ndec"], dtype=np.int64)
    src = np.repeat(np.asarray(bc["src"], dtype=np.int64), ndec)
    block = np.searchsorted(np.asarray(kept), np.repeat(np.asarray(bc["cycle"], dtype=np.int64), ndec), side="right") - 1
    dst = np.asarray(dec["dst"], dtype=np.int64)
    fate = np.asarray(dec["fate"], dtype=np.int64)
    nk = len(kept)
    oor = np.bincount(block[fate == OUT_OF_RANGE], minlength=nk)
    key = (block * n + src) * n + dst
    keys, inverse = np.unique(key, return_inverse=True)
    counts = np.bincount(inverse * nf + fate, minlength=len(keys) * nf).reshape(-1, nf)
    keep = counts.sum(1) > counts[:, OUT_OF_RANGE]
    keys, counts = keys[keep], counts[keep]
    kb, ks, kd = keys // (n * n), (keys // n) % n, keys % n
    offsets = np.concatenate([[0], np.cumsum(np.bincount(kb, minlength=nk))])
    return {
        "off": enc(offsets, "u4"),
        "src": enc(ks, "u2"),
        "dst": enc(kd, "u2"),
        "counts": _counts(counts),  # [row, fate]
        "oor": enc(oor, "u4"),
    }


def _aggregate_counts(db, cycle_index, kept, n, nf):
    """_aggregate's result from a log of level states: its message_counts (per cycle, kind,
    edge and fate; out_of_range per sender) hold exactly what the aggregates sum."""
    kept = np.asarray(kept)
    nk = len(kept)
    oor = np.zeros(nk, dtype=np.int64)
    per = defaultdict(lambda: np.zeros(nf, dtype=np.int64))
    for cycle, src, dst, code, k in db.execute(
            "SELECT m.cycle, m.src, m.dst, m.fate, sum(m.messages) FROM message_counts m JOIN fates f ON f.fate = m.fate "
            "GROUP BY m.cycle, m.src, m.dst, m.fate"):
        if cycle not in cycle_index:
            continue
        b = int(np.searchsorted(kept, cycle_index[cycle], side="right") - 1)
        if code == OUT_OF_RANGE:
            oor[b] += k
        elif dst is not None:
            per[(b, src, dst)][code] += k
    keys = sorted(per)
    counts = np.array([per[k] for k in keys], dtype=np.int64).reshape(-1, nf)
    kb = np.array([k[0] for k in keys], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(np.bincount(kb, minlength=nk))])
    return {
        "off": enc(offsets, "u4"),
        "src": enc([k[1] for k in keys], "u2"),
        "dst": enc([k[2] for k in keys], "u2"),
        "counts": _counts(counts),
        "oor": enc(oor, "u4"),
    }


STRIDES = [1, 2, 5, 10, 20, 50, 100]

# The frames on the air (air.frame, level full; docs/VIEWER.md) never decide the mode: the
# page is chosen as without them, but with FRAME_FLOOR of the budget kept free, and the
# frames get the room it leaves, at most FRAME_SHARE of the budget (at least FRAME_FLOOR).
# Beyond that room, only the frames of one MPC cycle (the message's) in k are kept, k the
# first of FRAME_STRIDES that fits; beyond the last, the earliest that fit.
FRAME_SHARE = 0.4
FRAME_FLOOR = 0.1
FRAME_STRIDES = [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000]


def _uint(a):
    """An array of counts in the smallest unsigned type that holds its largest value (f8 above u4)."""
    a = np.asarray(a, dtype=np.int64)
    top = int(a.max()) if a.size else 0
    return enc(a, "u1" if top <= 0xFF else "u2" if top <= 0xFFFF else "u4" if top <= 0xFFFFFFFF else "f8")


def _frame_columns(rows):
    """The page's columns of channel.frames rows: src, kind, iteration, lost_to_traffic,
    the airtime [ns] and the starts as deltas [ns] (the first from 0), sorted by start."""
    a = np.array(rows, dtype=np.int64).reshape(-1, len(channel.FRAME_COLUMNS))
    t0, t1 = a[:, 6], a[:, 7]
    return {"src": enc(a[:, 1], "u2"), "kind": enc(a[:, 3], "u1"), "iter": _uint(a[:, 5]), "lost": _uint(a[:, 11]),
            "dur": _uint(t1 - t0), "dt0": _uint(np.diff(t0, prepend=0))}


def _frames(db, counts, room_bytes):
    """The frames on the air for the page, in room_bytes of its JSON: (their columns,
    {frames_total, frames_kept, frame_stride, frames_until_s}), or (None, ...) without
    frames. counts: channel.frame_counts. Only the kept frames are read from the log."""
    total = sum(counts.values())
    info = {"frames_total": total, "frames_kept": 0, "frame_stride": 1, "frames_until_s": None}
    if not total:
        return None, info
    top_it, top_lost, top_dur = db.execute(
        "SELECT max(b & 65535), max(CAST(v2 AS INTEGER)), max(t_ns - c) FROM records WHERE kind = 'air.frame'").fetchone()
    width = lambda v: 1 if v <= 0xFF else 2 if v <= 0xFFFF else 4 if v <= 0xFFFFFFFF else 8  # noqa: E731
    per_frame = 4 / 3 * (2 + 1 + width(top_it) + width(top_lost) + width(top_dur) + 4)  # base64 bytes
    limit = max(1, int(room_bytes / per_frame))
    stride = next((k for k in FRAME_STRIDES if sum(n for c, n in counts.items() if c % k == 0) <= limit),
                  FRAME_STRIDES[-1])
    rows = channel.frames(db, stride, limit + 1)
    n = min(limit, len(rows))
    cols = _frame_columns(rows[:n])
    size = len(json.dumps(cols))
    while size > room_bytes and n > 1:  # wider deltas than estimated (strided frames far apart)
        n = max(1, int(n * room_bytes / size) - 1)
        cols = _frame_columns(rows[:n])
        size = len(json.dumps(cols))
    if n < len(rows):  # the earliest only: until the start of the first left out
        info["frames_until_s"] = rows[n][6] / 1e9
    info.update(frames_kept=n, frame_stride=stride)
    return cols, info


def _busy(db, cycle_index, C):
    """Per cycle index: the channel.sample busy fractions' sum, count, min and max over the
    robots (count 0, min/max NaN, for a cycle without samples)."""
    total, count = np.zeros(C), np.zeros(C, dtype=np.int64)
    lo, hi = np.full(C, np.inf), np.full(C, -np.inf)
    for cycle, s, n, mn, mx in channel.busy_per_cycle(db):
        k = cycle_index.get(cycle)
        if k is None or not n:
            continue
        total[k], count[k], lo[k], hi[k] = s, n, mn, mx
    return total, count, lo, hi


def _busy_blocks(busy, kept, C):
    """busy pooled over the kept cycles' blocks: mean, min and max over the robots and cycles (NaN: no samples)."""
    total, count, lo, hi = busy
    block = np.searchsorted(kept, np.arange(C), side="right") - 1
    n = np.bincount(block, weights=count, minlength=len(kept))
    s = np.bincount(block, weights=total, minlength=len(kept))
    bl, bh = np.full(len(kept), np.inf), np.full(len(kept), -np.inf)
    np.minimum.at(bl, block, lo)
    np.maximum.at(bh, block, hi)
    ok = n > 0
    mean = np.where(ok, s / np.maximum(n, 1), np.nan)
    return {"busy_mean": enc(mean, "f4"), "busy_min": enc(np.where(ok, bl, np.nan), "f4"),
            "busy_max": enc(np.where(ok, bh, np.nan), "f4")}


def _robot_samples(db, cycle_index, C, n):
    """Per cycle index and robot ([C, n]) from channel.sample: the busy fraction sensed (NaN
    without a sample), frames sent, frames collided and receptions lost to the traffic."""
    busy = np.full((C, n), np.nan)
    counts = np.zeros((3, C, n), dtype=np.int64)
    if not C:
        return busy, counts
    a = np.array(channel.samples(db), dtype=float).reshape(-1, len(channel.SAMPLE_COLUMNS))  # NULL: NaN
    numbers = np.array(sorted(cycle_index, key=cycle_index.get), dtype=np.int64)  # by index, ascending
    cyc, robot = a[:, 0].astype(np.int64), a[:, 1].astype(np.int64)
    k = np.minimum(np.searchsorted(numbers, cyc), C - 1)
    ok = (numbers[k] == cyc) & (robot >= 0) & (robot < n)  # a sample of a cycle without cycle.begin: not shown
    k, robot, a = k[ok], robot[ok], a[ok]
    busy[k, robot] = a[:, 4]
    counts[:, k, robot] = np.nan_to_num(a[:, 5:8]).astype(np.int64).T
    return busy, counts


def _robot_blocks(samples, kept, detail):
    """The robots' channel figures per kept cycle (a block of cycles when strided), each
    [kept, robot]: the busy fraction's mean over the block's sampled cycles (NaN: none),
    and the counts summed over the block."""
    busy, counts = samples
    if not len(kept):
        return {k: enc(np.zeros(0), t) for k, t in
                (("robot_busy", "f4"), ("robot_sent", "u1"), ("robot_collided", "u1"), ("robot_rx_lost", "u1"))}
    ok = np.isfinite(busy)
    total = np.add.reduceat(np.where(ok, busy, 0.0), kept, axis=0)
    n = np.add.reduceat(ok.astype(np.int64), kept, axis=0)
    mean = np.where(n > 0, total / np.maximum(n, 1), np.nan)
    sent, collided, lost = (np.add.reduceat(a, kept, axis=0) for a in counts)
    return {"robot_busy": enc(mean, "f4" if detail else "q2"), "robot_sent": _uint(sent),
            "robot_collided": _uint(collided), "robot_rx_lost": _uint(lost)}


def replay_data(db, mode="auto", budget_bytes=BUDGET_BYTES):
    """The viewer's data (a JSON-able dict). mode: auto (aggregated above the budget),
    detail or aggregated."""
    level = require_level(db, "states", "replay.html")
    if mode == "detail":
        require_level(db, "full", "replay.html's message detail (replay mode 'detail')")
    if level != "full":
        mode = "aggregated"  # from message_counts
    info = run_info(db)
    fates = dense_names(fate_names(db))
    kinds = dense_names(kind_names(db))
    n = info["robots"]
    radius = info["radius_m"]
    robots = db.execute("SELECT robot, x0_m, y0_m FROM robots ORDER BY robot").fetchall()
    times_ns, cols = _states(db, n)
    x, y, th1, th2, phi = cols
    grid = field_grid(db)
    cyc = db.execute("SELECT a, min(t_ns) FROM records WHERE kind = 'cycle.begin' GROUP BY a ORDER BY a").fetchall()
    cycle_numbers = [c for c, _ in cyc]
    cycle_index = {c: k for k, c in enumerate(cycle_numbers)}
    C = len(cyc)
    nb = np.full((C, n), 65535, dtype=np.int64)
    for c, robot, k in db.execute("SELECT a, robot, b FROM records WHERE kind = 'cycle.begin'"):
        nb[cycle_index[c], robot] = k
    iters = np.zeros((C, n), dtype=np.int64)
    for c, robot, k in db.execute("SELECT a, robot, b FROM records WHERE kind = 'theta.apply'"):
        if c in cycle_index:
            iters[cycle_index[c], robot] = k
    n_max = max(1, db.execute("SELECT coalesce(max(iteration) + 1, 1) FROM admm").fetchone()[0])
    primal = np.full((C, n, n_max), np.nan)
    dual = np.full((C, n, n_max), np.nan)
    for c, it, robot, p, d in db.execute("SELECT cycle, iteration, robot, primal_residual_m_s, dual_residual_m_s FROM admm"):
        if c in cycle_index:
            primal[cycle_index[c], robot, it] = np.nan if p is None else p
            dual[cycle_index[c], robot, it] = np.nan if d is None else d
    stale = [(cycle_index[c], r, p, b) for r, p, c, b in db.execute(
        "SELECT robot, peer, a, b FROM records WHERE kind = 'msg.stale' ORDER BY seq") if c in cycle_index]
    prox = _proximity(times_ns, x, y, radius)
    bc, dec, orphans = _messages(db, cycle_index)
    down, since = [], {}
    for t_ns, kind, robot in db.execute(
            "SELECT t_ns, kind, robot FROM records WHERE kind IN ('robot.crash', 'robot.restart') ORDER BY seq"):
        if kind == "robot.crash":
            since.setdefault(robot, t_ns)
        elif robot in since:
            down.append([robot, since.pop(robot) * 1e-9, t_ns * 1e-9])
    down += [[r, t * 1e-9, None] for r, t in sorted(since.items())]
    topo = [(t * 1e-9, k, a, b) for t, k, a, b in db.execute("SELECT t_ns, kind, a, b FROM topology ORDER BY t_ns")]
    # The shared radio channel (none for the ideal channel: the page's data are as before)
    has_channel = channel.has_channel(db)
    if has_channel:
        busy = _busy(db, cycle_index, C)
        robot_samples = _robot_samples(db, cycle_index, C, n)
        frame_counts = channel.frame_counts(db)  # the frames themselves are read once their room is known

    xs = [v for v in (x[np.isfinite(x)].tolist() + [r[1] for r in robots]) if np.isfinite(v)]
    ys = [v for v in (y[np.isfinite(y)].tolist() + [r[2] for r in robots]) if np.isfinite(v)]
    bbox = [min(xs) - 2 * radius, min(ys) - 2 * radius, max(xs) + 2 * radius, max(ys) + 2 * radius]
    if grid is not None:
        bbox = [min(bbox[0], float(grid[0].min())), min(bbox[1], float(grid[1].min())),
                max(bbox[2], float(grid[0].max())), max(bbox[3], float(grid[1].max()))]

    def build(detail, stride=1):
        kept = np.arange(0, C, stride)
        ks = _kept_samples(times_ns, [cyc[k][1] for k in kept]) if stride > 1 else np.arange(len(times_ns))
        d = {
            "meta": {"scenario": info["scenario"], "seed": info["seed"], "status": info["status"],
                     "fingerprint": info["fingerprint"], "robots": n, "radius_m": radius, "n_max": n_max,
                     "mode": "detail" if detail else "aggregated", "budget_bytes": budget_bytes,
                     "cycle_stride": stride,
                     "fates": fates, "kinds": kinds,
                     "fate_colors": {f: fate_color(f, code=k) for k, f in enumerate(fates)},
                     "near_miss_factor": NEAR_MISS_FACTOR, "bbox": bbox,
                     "orphan_decisions": orphans, "summary": info["summary"], "stale_total": len(stale)},
            "start": [[r[1], r[2]] for r in robots],
            "curve": _curve(grid),
            "times": enc(times_ns[ks] * 1e-9, "f8"),
            "x": enc(x[ks], "f4" if detail else "q2"),
            "y": enc(y[ks], "f4" if detail else "q2"),
            "th1": enc(th1[ks], "f4" if detail else "q2"),
            "th2": enc(th2[ks], "f4" if detail else "q2"),
            "cycles": enc([cycle_numbers[k] for k in kept], "i4"),
            "cycle_t": enc([cyc[k][1] * 1e-9 for k in kept], "f8"),
            "nb": enc(nb[kept], "u2"),
            "iters": enc(iters[kept], "u1"),
            "prox": _prox_arrays(prox, ks),
            "topology": topo,
            "down": down,
            # messages thrown away as stale (msg.stale: arrived after their waiting window)
            # per kept cycle (a block of `stride` cycles), in both modes, beside the losses
            "stale_per_cycle": enc(np.bincount(np.searchsorted(kept, [s[0] for s in stale], side="right") - 1,
                                               minlength=len(kept)) if stale else np.zeros(len(kept)), "u4"),
        }
        if has_channel:
            d["meta"]["channel"] = dict(_frames(db, {}, 0)[1], frames_total=sum(frame_counts.values()), level=level)
            d["channel"] = _busy_blocks(busy, kept, C)  # the frames come last (with_frames)
            # each robot's own figures, for the robot panel: within the budget like the rest
            d["channel"].update(_robot_blocks(robot_samples, kept, detail))
        if grid is not None:
            gx, gy, gphi = grid
            d["field"] = {"nx": gx.shape[1], "ny": gx.shape[0], "x0": float(gx[0, 0]), "y0": float(gy[0, 0]),
                          "x1": float(gx[0, -1]), "y1": float(gy[-1, 0]), "phi": enc(gphi, "f4")}
        if detail:
            d["phi"] = enc(phi, "f4")
            d["primal"] = enc(primal, "f4")
            d["dual"] = enc(dual, "f4")
            d["stale"] = {k: enc([s[i] for s in stale], t) for i, (k, t) in
                          enumerate([("c", "u4"), ("dst", "u2"), ("src", "u2"), ("it", "u2")])}
            delay = np.asarray(dec["delay"], dtype=np.float64)
            d["msg"] = {
                "cycle": enc(bc["cycle"], "u4"), "kind": enc(bc["kind"], "u1"), "iter": enc(bc["iter"], "u2"),
                "src": enc(bc["src"], "u2"), "t": enc(np.asarray(bc["t"], dtype=np.float64) * 1e-9, "f8"),
                "ndec": enc(bc["ndec"], "u2"), "dst": enc(dec["dst"], "u2"), "fate": enc(dec["fate"], "u1"),
            }
            if np.nanmax(np.append(delay, 0.0)) > 0:
                d["msg"]["delay"] = enc(delay, "f4")
        else:
            last = (np.maximum(iters, 1) - 1)[kept]
            d["primal"] = enc(np.take_along_axis(primal[kept], last[:, :, None], 2)[:, :, 0], "f4")
            d["dual"] = enc(np.take_along_axis(dual[kept], last[:, :, None], 2)[:, :, 0], "f4")
            d["agg"] = (_aggregate(bc, dec, kept, n, len(fates)) if level == "full"
                        else _aggregate_counts(db, cycle_index, kept, n, len(fates)))
        return d

    room = lambda d: budget_bytes - TEMPLATE_BYTES - len(json.dumps(d))  # noqa: E731
    reserve = FRAME_FLOOR * budget_bytes if has_channel and frame_counts else 0
    fits = lambda d: room(d) >= reserve  # noqa: E731

    def with_frames(d):
        if has_channel and frame_counts:
            frames, frames_info = _frames(db, frame_counts, min(FRAME_SHARE * budget_bytes, max(reserve, room(d))))
            d["channel"]["frames"] = frames
            d["meta"]["channel"].update(frames_info)
        return d

    if mode == "detail":
        return with_frames(build(True))
    if mode == "auto":
        d = build(True)
        if fits(d):
            return with_frames(d)
    for stride in STRIDES:
        d = build(False, stride)
        if fits(d) or stride == STRIDES[-1]:
            return with_frames(d)




def write_replay(db, outfile, mode="auto", budget_bytes=BUDGET_BYTES):
    """Writes the self-contained replay page; returns (its size in bytes, the data's mode)."""
    d = replay_data(db, mode, budget_bytes)
    page = (HERE / "replay.html").read_text(encoding="utf-8")
    script = viewer_script()
    data = json.dumps(d, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    title = html.escape(f"dmpcsim replay: {d['meta']['scenario']} (seed {d['meta']['seed']})")
    page = (page.replace("__TITLE__", title)
            .replace("/*__SCRIPT__*/", script.replace("</script", "<\\/script"))
            .replace("/*__DATA__*/", data))
    outfile = pathlib.Path(outfile)
    tmp = outfile.with_suffix(".html.tmp")
    tmp.write_text(page, encoding="utf-8")
    tmp.replace(outfile)
    return outfile.stat().st_size, d["meta"]["mode"]


def main(argv=None):
    import argparse
    ap = argparse.ArgumentParser(description="Writes replay.html for a run log.")
    ap.add_argument("log")
    ap.add_argument("-o", "--out", required=True, help="the HTML file")
    ap.add_argument("--mode", choices=["auto", "detail", "aggregated"], default="auto")
    ap.add_argument("--budget-bytes", type=int, default=BUDGET_BYTES)
    a = ap.parse_args(argv)
    size, mode = write_replay(open_log(a.log), a.out, a.mode, a.budget_bytes)
    print(f"wrote {a.out}: {size} bytes, {mode} mode")


if __name__ == "__main__":
    main()
