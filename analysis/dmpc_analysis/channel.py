"""The shared radio channel of a run (network.channel.mac "dcf" or "tdma"; docs/CHANNEL.md),
from its event log: what the figure `channel` (run_plots.py), load_channel (loaders.py)
and the viewer's frames (replay.py) read.

Two record kinds, read from the `records` table by kind (not through the views
air_frames and channel_cycles, so that any log of schema version 5 serves, also one
written before the views existed; docs/EVENTLOG.md):

- `channel.sample`, per MPC cycle and robot (levels full and states): robot, a = the
  cycle (the sample period [cycle dt, (cycle + 1) dt)), b = busy_ns, c = frames_sent,
  d = frames_collided, v0 = busy_fraction (of dt), v1 = rx_lost_to_traffic, t_ns = the
  period's end;
- `air.frame`, per frame (level full only): robot = the sender, a = the message id
  (broadcasts.id), b = its label (kind << 56 | cycle << 16 | iteration), c = t_start_ns,
  t_ns = t_end_ns, d = bytes_on_air, v0 = backoff_slots, v1 = reached, v2 =
  lost_to_traffic.

A log of the ideal channel has neither: has_channel() is False and nothing here is drawn.

Collision loss is the run summary's channel.collision_loss (docs/SUMMARY.md;
study/run/src/summary_channel.cpp), per cycle: of the decisions on the messages of the
cycle that the air decided (delivered, collision, preamble_missed, half_duplex,
below_sensitivity), the share lost to collision + preamble_missed; half-duplex loss the
share lost to half_duplex. Messages are counted by their own cycle (their label), from
the receptions at level full and from edge_counts at level states, which give the same
counts. (The denominator is the summary's, not every decision but out_of_range: the two
differ only where a fate the air does not decide, such as random_loss, link_down,
node_down or mac_queue_full, occurs; then the figure agrees with the summary.)
"""
import numpy as np

from .logdata import require_level

# The fates the air decides (the denominator of the summary's collision_loss) and those
# that are the traffic's own doing (its numerator), by name as the log's fates table has them.
AIR_DECIDED = ("delivered", "collision", "preamble_missed", "half_duplex", "below_sensitivity")
LOST_TO_TRAFFIC = ("collision", "preamble_missed")
HALF_DUPLEX = ("half_duplex",)

SAMPLE_COLUMNS = ("cycle", "robot", "t_end_ns", "busy_ns", "busy_fraction", "frames_sent", "frames_collided",
                  "rx_lost_to_traffic")
FRAME_COLUMNS = ("event_seq", "src", "message_id", "kind", "cycle", "iteration", "t_start_ns", "t_end_ns",
                 "bytes_on_air", "backoff_slots", "reached", "lost_to_traffic")


def has_channel(db):
    """True if the log has channel records (a run on a shared radio channel, level full or
    states). A log of the ideal channel, or of level summary, has none."""
    return db.execute("SELECT 1 FROM records WHERE kind IN ('channel.sample', 'air.frame') LIMIT 1").fetchone() is not None


def samples(db):
    """The channel.sample records as rows of SAMPLE_COLUMNS, by (cycle, robot)."""
    return db.execute(
        "SELECT a, robot, t_ns, b, v0, c, d, CAST(v1 AS INTEGER) FROM records WHERE kind = 'channel.sample' "
        "ORDER BY a, robot, seq").fetchall()


def frames(db, stride=1, limit=-1):
    """The air.frame records as rows of FRAME_COLUMNS, by start time (then record order).
    kind, cycle and iteration are unpacked from the message's label. stride: only the
    frames of the messages of every stride-th cycle (cycle % stride = 0); limit: at most
    that many (the earliest; -1: all)."""
    return db.execute(
        "SELECT seq, robot, a, (b >> 56) & 255, (b >> 16) & 4294967295, b & 65535, c, t_ns, d, "
        "CAST(v0 AS INTEGER), CAST(v1 AS INTEGER), CAST(v2 AS INTEGER) FROM records WHERE kind = 'air.frame' "
        "AND ((b >> 16) & 4294967295) % ? = 0 ORDER BY c, seq LIMIT ?", (stride, limit)).fetchall()


def frame_counts(db):
    """{cycle: frames} of the messages of each cycle (by their label), without reading the frames."""
    return dict(db.execute("SELECT (b >> 16) & 4294967295, count(*) FROM records WHERE kind = 'air.frame' "
                           "GROUP BY 1").fetchall())


def busy_per_cycle(db):
    """Per cycle with samples: (cycle, sum, count, min, max) of the robots' busy fractions."""
    return db.execute("SELECT a, sum(v0), count(v0), min(v0), max(v0) FROM records WHERE kind = 'channel.sample' "
                      "GROUP BY a ORDER BY a").fetchall()


def period_ns(db):
    """The sample period (the MPC cycle dt) [ns], from the channel.sample times: a cycle's
    record is written at its end, (cycle + 1) dt exactly. None without samples."""
    row = db.execute("SELECT a, t_ns FROM records WHERE kind = 'channel.sample' ORDER BY a DESC LIMIT 1").fetchone()
    if row is None:
        return None
    return row[1] // (row[0] + 1)


def busy_data(db):
    """Per cycle with samples: (cycles, cycle start [s] = cycle dt, busy fraction: mean,
    min and max over the robots)."""
    rows = db.execute(
        "SELECT a, avg(v0), min(v0), max(v0) FROM records WHERE kind = 'channel.sample' GROUP BY a ORDER BY a").fetchall()
    dt = period_ns(db)
    a = np.array(rows, dtype=float).reshape(-1, 4)
    cycles = a[:, 0].astype(np.int64)
    return cycles, cycles * (dt or 0) / 1e9, a[:, 1], a[:, 2], a[:, 3]


def decision_counts(db):
    """{cycle: {fate name: decisions}} on the messages of each cycle (by the message's own
    cycle): from the receptions at level full, from edge_counts at level states."""
    if require_level(db, "states", "the channel's collision loss") == "full":
        rows = db.execute(
            "SELECT b.cycle, f.name, count(*) FROM receptions r JOIN broadcasts b ON b.event_seq = r.tx_seq "
            "JOIN fates f ON f.fate = r.fate GROUP BY b.cycle, f.name").fetchall()
    else:
        rows = db.execute(
            "SELECT e.cycle, f.name, sum(e.beacons + e.updates + e.consensus) FROM edge_counts e "
            "JOIN fates f ON f.fate = e.fate GROUP BY e.cycle, f.name").fetchall()
    out = {}
    for cycle, name, n in rows:
        out.setdefault(cycle, {})[name] = n
    return out


def loss_counts(db):
    """Per cycle with decisions: (cycles, air-decided decisions, those lost to the traffic
    (collision + preamble_missed), those lost to half_duplex), integer arrays."""
    counts = decision_counts(db)
    cycles = np.array(sorted(counts), dtype=np.int64)

    def total(names):
        return np.array([sum(counts[c].get(f, 0) for f in names) for c in cycles], dtype=np.int64)

    return cycles, total(AIR_DECIDED), total(LOST_TO_TRAFFIC), total(HALF_DUPLEX)


def share(part, whole):
    """part / whole, NaN where whole is 0."""
    part, whole = np.asarray(part, dtype=float), np.asarray(whole, dtype=float)
    return np.divide(part, whole, out=np.full(part.shape, np.nan), where=whole > 0)


def channel_data(db):
    """What the figure `channel` plots: {"busy": busy_data, "loss": (cycles, cycle start
    [s], collision loss, half-duplex loss, air-decided decisions) per cycle,
    "collision_loss", "half_duplex_loss": over the run (the summary's channel figures),
    "dt_s": the cycle}."""
    cycles, t, mean, lo, hi = busy_data(db)
    lc, decided, lost, half = loss_counts(db)
    dt = period_ns(db) or 0
    return {"busy": (cycles, t, mean, lo, hi),
            "loss": (lc, lc * dt / 1e9, share(lost, decided), share(half, decided), decided),
            "collision_loss": float(share(lost.sum(), decided.sum())),
            "half_duplex_loss": float(share(half.sum(), decided.sum())), "dt_s": dt / 1e9}
