"""pandas loaders for a run log and a sweep directory (issue #28), on logfile.py's
validated, read-only open (issue #30): a log from elsewhere is refused with a LogError
(a ValueError) before anything is read; a missing file with logfile.MissingFileError (a
LogError and a FileNotFoundError), a log of another schema version with
logfile.SchemaVersionError, which names both versions.

    from dmpc_analysis import load_run, load_sweep, plot_trajectories
    run = load_run("run.sqlite")
    run.states          # t_s, robot, x_m, y_m, theta1_m_s, theta2_m_s, phi
    run.fates           # one row per receiver decision; fate and kind categorical
    plot_trajectories(run, ax=ax)
    ch = load_channel("run.sqlite")   # a shared radio channel: {"cycles": ..., "frames": ...}

load_run opens and validates only; each DataFrame is read on first use, then kept
(functools.cached_property). Columns carry their unit in their name (`_s`, `_m`, `_m_s`,
`_bytes`) as the log's views do; fates and message kinds are pandas Categoricals whose
categories are the log's own `fates` and `message_kinds` tables in code order, so that a
fate added to the simulator is one more category, not an error.

The message tables are read from the base tables (broadcasts with their decisions,
arrivals) with numpy, in one pass shared by `messages`, `fates` and `robot_cycles`: the
views message_rows / message_fates / robot_cycles of eventlog/schema.sql stay the
definitions (tests/test_loaders.py checks every column against them), but SQLite's JSON
unpacking and string grouping made those views 2 s of the paper log's 2.6 s
(docs/PERFORMANCE.md, "Loading a log into pandas").
"""
import functools
import pathlib

import numpy as np

from . import logdata, logfile


def _pandas():
    import pandas as pd  # imported on use: the report itself does not need pandas
    return pd


def _codes(names, values):
    """Categorical codes of `values` (codes of a log table, e.g. fates.fate) against the
    table `names` ({code: name}, in code order): position of each value's code; -1 (NaN)
    for a code the table lacks."""
    lookup = np.full(256, -1, dtype=np.int64)
    for pos, code in enumerate(names):
        if 0 <= code < 256:
            lookup[code] = pos
    v = np.asarray(values, dtype=np.int64)
    out = np.full(len(v), -1, dtype=np.int64)
    ok = (v >= 0) & (v < 256)
    out[ok] = lookup[v[ok]]
    return out


class _OpenFile:
    """What Run and Sweep share: the validated connection, closing, and the figures' data
    computed once (figure_data)."""

    @property
    def db(self):
        """The validated, read-only connection (logfile.Connection): SQL of your own."""
        return self._db

    def close(self):
        self._db.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def figure_data(self, key, compute):
        """compute(db), once per object: what a figure plots (run_plots' *_data functions,
        sweep_plots.series), so that the report's figure and its data come from one
        computation, and a second figure of the same data reads it once."""
        if key not in self._figure_data:
            self._figure_data[key] = compute(self._db)
        return self._figure_data[key]


class Run(_OpenFile):
    """One run log: lazily read DataFrames, the summary (a dict) and the scenario (text).

    Every DataFrame property is read on first access and cached; load_run() itself only
    opens and validates the log (logfile.open_log)."""

    def __init__(self, path, _db=None):
        self.path = pathlib.Path(path)
        self._db = logfile.open_log(path) if _db is None else _db
        row = self._db.run
        self.summary = row["summary"] or {}
        self.scenario = row["scenario_text"]
        self.name = row["scenario_name"]
        self.seed = row["seed"]
        self.status = row["status"]
        self.level = row["db_level"]
        self.fingerprint = row["fingerprint"]
        self.robot_count = self._db.robots
        self._fates = logdata.fate_names(self._db)     # {code: name}, by code
        self._kinds = logdata.kind_names(self._db)
        self.fate_names = list(self._fates.values())
        self.kind_names = list(self._kinds.values())
        self._figure_data = {}

    @classmethod
    def from_connection(cls, db, path=None):
        """A Run on a connection that logfile.open_log returned (the report's): closing the
        Run closes it."""
        return cls(path or db.path, _db=db)

    def __repr__(self):
        return f"<Run {self.path.name}: {logfile.clip(self.name or '', 40)}, seed {self.seed}, {self.robot_count} robots>"

    def _frame(self, sql, params=()):
        pd = _pandas()
        cur = self._db.execute(sql, params)
        cols = [d[0] for d in cur.description]
        return pd.DataFrame.from_records(cur.fetchall(), columns=cols)

    def _columns(self, sql, names, dtypes):
        """A query's rows as numpy columns: {name: array of dtype} (no NULL in them)."""
        return _numpy_columns(self._db.execute(sql).fetchall(), names, dtypes)

    def _categorical(self, codes, table, extra=()):
        """A Categorical of the log's codes against one of its tables ({code: name})."""
        pd = _pandas()
        return pd.Categorical.from_codes(_codes(table, codes) + len(extra), categories=list(extra) + list(table.values()))

    @functools.cached_property
    def robots(self):
        """robot, x0_m, y0_m, radius_m."""
        return self._frame("SELECT robot, x0_m, y0_m, radius_m FROM robots ORDER BY robot")

    @functools.cached_property
    def states(self):
        """Every plant sample: t_s, robot, x_m, y_m, theta1_m_s, theta2_m_s, phi (time order;
        theta applied from that sample on)."""
        pd = _pandas()
        c = self._columns("SELECT t_ns, robot, x_m, y_m, theta1_m_s, theta2_m_s, phi FROM states ORDER BY event_seq",
                          ["t_ns", "robot", "x_m", "y_m", "theta1_m_s", "theta2_m_s", "phi"],
                          [np.int64, np.int64] + [float] * 5)
        c["t_s"] = c.pop("t_ns") / 1e9
        return pd.DataFrame(c, columns=["t_s", "robot", "x_m", "y_m", "theta1_m_s", "theta2_m_s", "phi"])

    @functools.cached_property
    def _decisions(self):
        """The broadcasts and every receiver decision, as numpy columns: (broadcasts,
        decisions), the decisions by event_seq with `b`, the row of their broadcast. The
        receptions view of eventlog/schema.sql unpacked in Python: the decisions recorded in
        broadcasts.decisions (event_seq: the broadcast's + 1, + 2, ...; delay 0) and the
        arrivals whose broadcast the log has. None if the decisions do not parse as
        open_log's checks promise (then the views are read instead)."""
        names = ["event_seq", "id", "t_ns", "kind", "src", "cycle", "iteration", "size_bytes"]
        rows = self._db.execute(f"SELECT {', '.join(names)}, decisions FROM broadcasts ORDER BY event_seq").fetchall()
        cols = list(zip(*rows)) if rows else [()] * 9
        b = {n: np.array(c, dtype=np.int64) for n, c in zip(names, cols[:8])}
        texts = cols[8]
        read = logfile.decision_numbers(texts)  # as open_log checked them: pairs of integers
        if read is None:
            return None
        counts, flat = read
        brow = np.repeat(np.arange(len(counts)), counts)
        within = np.arange(len(brow)) - np.repeat(np.cumsum(counts) - counts, counts)
        a = self._columns("SELECT event_seq, tx_seq, dst, fate, delay_ns FROM arrivals",
                          ["event_seq", "tx_seq", "dst", "fate", "delay_ns"], [np.int64] * 5)
        arow = np.searchsorted(b["event_seq"], a["tx_seq"])
        has = arow < len(b["event_seq"])
        has[has] = b["event_seq"][arow[has]] == a["tx_seq"][has]  # the view joins: no broadcast, no row
        d = {"event_seq": np.concatenate([b["event_seq"][brow] + 1 + within, a["event_seq"][has]]),
             "b": np.concatenate([brow, arow[has]]),
             "dst": np.concatenate([flat[:, 0], a["dst"][has]]),
             "fate": np.concatenate([flat[:, 1], a["fate"][has]]),
             "delay_ns": np.concatenate([np.zeros(len(brow), dtype=np.int64), a["delay_ns"][has]])}
        known = np.isin(d["fate"], list(self._fates))  # the view joins the fates table
        order = np.argsort(d["event_seq"][known], kind="stable")
        d = {k: v[known][order] for k, v in d.items()}
        return b, d

    def _message_columns(self, with_broadcasts):
        """The columns of messages (with_broadcasts) or fates, from _decisions."""
        b, d = self._decisions
        i = d["b"]
        t_sent = b["t_ns"][i]
        t_ns = t_sent + d["delay_ns"]
        delivered = d["fate"] == 0
        nan = np.full(len(i), np.nan)
        cols = {"t_ns": t_ns, "message_id": b["id"][i], "kind": b["kind"][i], "src": b["src"][i],
                "dst": d["dst"], "cycle": b["cycle"][i], "iteration": b["iteration"][i], "t_sent_ns": t_sent,
                "t_recv_s": np.where(delivered, t_ns / 1e9, nan), "size_bytes": b["size_bytes"][i],
                "fate": _codes(self._fates, d["fate"]), "delay_s": np.where(delivered, d["delay_ns"] * 1e-9, nan),
                "event_seq": d["event_seq"]}
        if with_broadcasts:
            n = len(b["event_seq"])
            sent = {"t_ns": b["t_ns"], "message_id": b["id"], "kind": b["kind"], "src": b["src"],
                    "dst": np.full(n, np.nan), "cycle": b["cycle"], "iteration": b["iteration"],
                    "t_sent_ns": b["t_ns"], "t_recv_s": np.full(n, np.nan), "size_bytes": b["size_bytes"],
                    "fate": np.full(n, -1), "delay_s": np.full(n, np.nan), "event_seq": b["event_seq"]}
            order = np.argsort(np.concatenate([sent["event_seq"], cols["event_seq"]]), kind="stable")
            cols = {k: np.concatenate([sent[k], cols[k]])[order] for k in cols}
        return cols

    def _message_frame(self, with_broadcasts):
        pd = _pandas()
        c = self._message_columns(with_broadcasts)
        extra = ["sent"] if with_broadcasts else []
        out = {"t_s": c["t_ns"] / 1e9} if with_broadcasts else {}
        out.update({"message_id": c["message_id"], "kind": self._categorical(c["kind"], self._kinds),
                    "src": c["src"], "dst": c["dst"], "cycle": c["cycle"], "iteration": c["iteration"],
                    "t_sent_s": c["t_sent_ns"] / 1e9, "t_recv_s": c["t_recv_s"], "delay_s": c["delay_s"],
                    "size_bytes": c["size_bytes"],
                    "fate": pd.Categorical.from_codes(c["fate"] + len(extra), categories=extra + self.fate_names)})
        return pd.DataFrame(out)

    @functools.cached_property
    def messages(self):
        """Every message record, by event_seq: the broadcasts (dst NaN, fate 'sent') and the
        receiver decisions. t_s (when it happened: sent, or decided), message_id, kind, src,
        dst, cycle, iteration, t_sent_s, t_recv_s (delivered only), delay_s (delivered only),
        size_bytes, fate (categories 'sent' and the log's fates table). The messages view."""
        if self._decisions is None:
            df = self._frame(
                "SELECT m.t_ns / 1e9 AS t_s, m.id AS message_id, m.kind, m.src, m.dst, m.cycle, m.iteration, "
                "m.t_sent_ns / 1e9 AS t_sent_s, m.t_recv_ns / 1e9 AS t_recv_s, m.delay_s, m.size_bytes, "
                "f.fate FROM message_rows m LEFT JOIN fates f ON f.name = m.fate ORDER BY m.event_seq")
            return self._from_view(df, ["sent"])
        return self._message_frame(True)

    @functools.cached_property
    def fates(self):
        """One row per receiver decision, by event_seq (the message_fates view):
        message_id, kind, src, dst, cycle, iteration, t_sent_s, t_recv_s, delay_s,
        size_bytes, fate (categories: the log's fates table)."""
        if self._decisions is None:
            df = self._frame(
                "SELECT m.id AS message_id, m.kind, m.src, m.dst, m.cycle, m.iteration, m.t_sent_ns / 1e9 AS t_sent_s, "
                "m.t_recv_ns / 1e9 AS t_recv_s, m.delay_s, m.size_bytes, f.fate FROM message_rows m "
                "JOIN fates f ON f.name = m.fate WHERE m.dst IS NOT NULL ORDER BY m.event_seq")
            return self._from_view(df, [])
        return self._message_frame(False)

    def _from_view(self, df, extra):
        """kind and fate codes of a view's rows as the Categoricals of _message_frame."""
        pd = _pandas()
        df["kind"] = self._categorical(df["kind"].to_numpy(dtype=np.int64), self._kinds)
        codes = _codes(self._fates, df["fate"].fillna(-1).to_numpy(dtype=np.int64)) + len(extra)
        codes[df["fate"].isna().to_numpy()] = 0 if extra else -1
        df["fate"] = pd.Categorical.from_codes(codes, categories=list(extra) + self.fate_names)
        return df

    ADMM_STATUSES = ["optimal", "max_iterations", "numerical_error", "invalid_problem"]  # the residuals view's names

    @functools.cached_property
    def admm(self):
        """One row per robot and ADMM iteration, by (cycle, iteration, robot): cycle,
        iteration, robot, t_s, primal_residual_m_s, dual_residual_m_s, cost, status
        (categorical: optimal, max_iterations, numerical_error, invalid_problem, and
        unknown_N for a code the simulator did not have), solver_iterations, solve_time_s
        (measured wall time; NaN if not recorded)."""
        pd = _pandas()
        names = ["cycle", "iteration", "robot", "t_ns", "primal_residual_m_s", "dual_residual_m_s", "cost", "status",
                 "solver_iterations", "solve_time_s"]
        rows = self._db.execute(f"SELECT {', '.join(names)} FROM admm ORDER BY cycle, iteration, robot").fetchall()
        cols = list(zip(*rows)) if rows else [()] * len(names)
        types = [np.int64] * 4 + [float] * 3 + [np.int64, np.int64, float]
        c = {n: np.array([np.nan if v is None else v for v in col] if t is float and None in col else col, dtype=t)
             for n, col, t in zip(names, cols, types)}
        status = c["status"]
        cats = self.ADMM_STATUSES + [f"unknown_{s}" for s in sorted(set(status.tolist()) - {0, 1, 2, 3})]
        codes = np.array([s if 0 <= s <= 3 else cats.index(f"unknown_{s}") for s in status.tolist()], dtype=np.int64) \
            if len(cats) > 4 else status
        c["status"] = pd.Categorical.from_codes(codes, categories=cats)
        c["t_s"] = c.pop("t_ns") / 1e9
        return pd.DataFrame(c, columns=["cycle", "iteration", "robot", "t_s", "primal_residual_m_s", "dual_residual_m_s",
                                        "cost", "status", "solver_iterations", "solve_time_s"])

    ROBOT_CYCLE_COLUMNS = ["robot", "cycle", "t_neighbours_s", "neighbours", "beacons_expected", "beacons_received",
                           "updates_expected", "updates_received", "z_expected", "z_received", "messages_lost",
                           "stale_received", "admm_iterations", "end_reason", "overrun", "hit_deadline"]

    @functools.cached_property
    def robot_cycles(self):
        """One row per robot and MPC cycle it began, by (robot, cycle): the robot_cycles view
        (docs/EVENTLOG.md, "Per-robot views"); end_reason categorical, overrun and
        hit_deadline nullable integers (pandas Int64: 1, 0 or <NA>)."""
        df = self._robot_cycles_fast()
        if df is None:  # level states (edge_counts), or what the fast path does not model: the view itself
            df = self._frame("SELECT * FROM robot_cycles")
        for col in ("overrun", "hit_deadline"):
            df[col] = df[col].astype("Int64")
        for col in set(self.ROBOT_CYCLE_COLUMNS) - {"t_neighbours_s", "end_reason", "overrun", "hit_deadline"}:
            if df[col].notna().all():  # (an empty frame's columns come as objects)
                df[col] = df[col].astype(np.int64)
        df["t_neighbours_s"] = df["t_neighbours_s"].astype(float)
        df["end_reason"] = df["end_reason"].astype("category")
        return df

    def _robot_cycles_fast(self):
        """The robot_cycles view computed from _decisions at level full (an empty
        edge_counts), when each robot's cycle has at most one cycle.begin, theta.apply and
        cycle.end; else None."""
        pd = _pandas()
        if self._decisions is None or self._db.execute("SELECT 1 FROM edge_counts LIMIT 1").fetchone():
            return None
        rec = self._frame("SELECT kind, robot, a AS cycle, b, t_ns, detail FROM records "
                          "WHERE kind IN ('cycle.begin', 'theta.apply', 'msg.stale', 'cycle.end')")
        per = {k: g.drop(columns="kind") for k, g in rec.groupby("kind", sort=False)}
        empty = rec.iloc[:0].drop(columns="kind")
        begins, applied, stale, ends = (per.get(k, empty) for k in ("cycle.begin", "theta.apply", "msg.stale", "cycle.end"))
        key = ["robot", "cycle"]
        if any(t.duplicated(key).any() for t in (begins, applied, ends)):
            return None
        b, d = self._decisions
        kinds = {n: c for c, n in self._kinds.items()}
        fates = {n: c for c, n in self._fates.items()}
        kind = b["kind"][d["b"]]
        ok = (d["fate"] != fates.get("out_of_range", -1))
        got = d["fate"] == fates.get("delivered", -1)
        rx = {"robot": d["dst"], "cycle": b["cycle"][d["b"]]}
        for prefix, name in (("beacons", "beacon"), ("updates", "update"), ("z", "consensus")):
            is_kind = kind == kinds.get(name, -1)
            rx[f"{prefix}_expected"] = (is_kind & ok).astype(np.int64)
            rx[f"{prefix}_received"] = (is_kind & got).astype(np.int64)
        counts = pd.DataFrame(rx).groupby(key, sort=False).sum()
        out = begins[key + ["t_ns", "b"]].rename(columns={"b": "neighbours"})
        out = out.join(counts, on=key)
        exp = [f"{p}_{w}" for p in ("beacons", "updates", "z") for w in ("expected", "received")]
        out[exp] = out[exp].fillna(0).astype(np.int64)
        out["messages_lost"] = sum(out[f"{p}_expected"] - out[f"{p}_received"] for p in ("beacons", "updates", "z"))
        out = out.join(stale.groupby(key).size().rename("stale_received"), on=key)
        iters = self._frame("SELECT robot, cycle, count(*) AS admm_iterations FROM admm GROUP BY robot, cycle")
        out = out.join(iters.set_index(key)["admm_iterations"], on=key)
        out = out.join(ends.set_index(key)["detail"].rename("end_reason"), on=key)
        out = out.join(applied.set_index(key)["t_ns"].rename("t_applied_ns"), on=key)
        for col in ("stale_received", "admm_iterations"):
            out[col] = out[col].fillna(0).astype(np.int64)
        first = begins[begins["robot"] == begins["robot"].min()] if len(begins) else begins
        dt = None
        if len(first) and first["cycle"].max() > first["cycle"].min():
            dt = int(first["t_ns"].max() - first["t_ns"].min()) // int(first["cycle"].max() - first["cycle"].min())
        out["overrun"] = (out["end_reason"] == "solve_overrun").astype("Int64").mask(out["end_reason"].isna())
        if dt is None:
            out["hit_deadline"] = pd.array([pd.NA] * len(out), dtype="Int64")
        else:
            deadline = (out["cycle"].astype(np.int64) + 1) * dt
            hit = (out["t_applied_ns"] >= deadline).astype("Int64")
            out["hit_deadline"] = hit.mask(out["t_applied_ns"].isna())
        out["t_neighbours_s"] = out["t_ns"].astype(np.int64) / 1e9
        return out.sort_values(key, kind="stable").reset_index(drop=True)[self.ROBOT_CYCLE_COLUMNS]

    @functools.cached_property
    def faults(self):
        """The scripted faults: t_s, kind, a, b (the topology table)."""
        return self._frame("SELECT t_ns / 1e9 AS t_s, kind, a, b FROM topology ORDER BY t_ns, event_seq")

    @functools.cached_property
    def _channel(self):
        return _channel_frames(self._db)

    @property
    def channel(self):
        """The shared radio channel per MPC cycle and robot (load_channel's "cycles"; empty
        for the ideal channel or level summary)."""
        return self._channel["cycles"]

    @property
    def air_frames(self):
        """The frames on the air (load_channel's "frames"; level full only, else empty)."""
        return self._channel["frames"]


def load_run(path):
    """A Run: opens and validates the log, reads nothing else (each DataFrame on first use).
    logfile.MissingFileError (a FileNotFoundError) if there is no such file,
    logfile.SchemaVersionError if it is a log of another schema version, logfile.LogError
    (a ValueError) if it is not a sound dmpcsim log."""
    return Run(path)


# The columns of load_channel's DataFrames (docs: analysis/README.md, "The shared radio channel").
CHANNEL_CYCLE_COLUMNS = ["cycle", "robot", "t_start_s", "t_end_s", "busy_s", "busy_fraction", "frames_sent",
                         "frames_collided", "rx_lost_to_traffic"]
CHANNEL_FRAME_COLUMNS = ["message_id", "src", "kind", "cycle", "iteration", "t_start_s", "t_end_s", "airtime_s",
                         "bytes_on_air", "backoff_slots", "reached", "lost_to_traffic"]


def load_channel(path):
    """The shared radio channel of a run log (network.channel.mac dcf or tdma; docs/CHANNEL.md),
    as {"cycles": DataFrame, "frames": DataFrame}, read through the validated open of
    load_run (logfile.LogError for a missing, unreadable or invalid file). From the log's
    `records` of kind channel.sample and air.frame (dmpc_analysis.channel).

    "cycles": one row per MPC cycle and robot (levels full and states), by cycle and robot:
      cycle, robot; t_start_s, t_end_s [s]: the cycle, [cycle dt, (cycle + 1) dt);
      busy_s [s]: the time the robot sensed the medium busy in it (carrier sense, receiving
      or sending); busy_fraction [1]: busy_s / dt; frames_sent: frames it put on the air
      (counted at their start); frames_collided: of its frames, those a neighbour lost to
      collision or preamble_missed (counted at their end); rx_lost_to_traffic: neighbours'
      frames it lost to collision or preamble_missed.
    "frames": one row per frame on the air (level full only; empty, with these columns, at
      level states), by start time: message_id (broadcasts.id, the messages' message_id),
      src, kind (categorical, the log's message_kinds), cycle and iteration (the message's),
      t_start_s, t_end_s [s]: on the air from t_start_s to t_end_s; airtime_s [s];
      bytes_on_air [B]: the MPDU (message, MAC header, FCS); backoff_slots: the backoff it
      waited out (0: immediate access, or TDMA); reached: the nodes its signal reached;
      lost_to_traffic: the neighbours that lost it to collision or preamble_missed.

    A log of the ideal channel (or of level summary) gives two empty DataFrames."""
    db = logfile.open_log(path)
    try:
        return _channel_frames(db)
    finally:
        db.close()


def _numpy_columns(rows, names, dtypes):
    """Rows of a query as {name: numpy array of its dtype} (no NULL in them)."""
    cols = list(zip(*rows)) if rows else [()] * len(names)
    return {n: np.array(c, dtype=t) for n, c, t in zip(names, cols, dtypes)}


def _channel_frames(db):
    """load_channel's two DataFrames, from an open log (numpy columns: pandas' object
    inference on the rows was most of the time)."""
    from . import channel
    pd = _pandas()
    dt = channel.period_ns(db) or 0
    c = _numpy_columns(channel.samples(db), channel.SAMPLE_COLUMNS, [np.int64] * 4 + [float] + [np.int64] * 3)
    cycles = pd.DataFrame({
        "cycle": c["cycle"], "robot": c["robot"], "t_start_s": c["cycle"] * dt / 1e9, "t_end_s": c["t_end_ns"] / 1e9,
        "busy_s": c["busy_ns"] / 1e9, "busy_fraction": c["busy_fraction"], "frames_sent": c["frames_sent"],
        "frames_collided": c["frames_collided"], "rx_lost_to_traffic": c["rx_lost_to_traffic"]},
        columns=CHANNEL_CYCLE_COLUMNS)
    f = _numpy_columns(channel.frames(db), channel.FRAME_COLUMNS, [np.int64] * len(channel.FRAME_COLUMNS))
    names = logdata.kind_names(db)
    frames = pd.DataFrame({
        "message_id": f["message_id"], "src": f["src"],
        "kind": pd.Categorical.from_codes(_codes(names, f["kind"]), categories=list(names.values())),
        "cycle": f["cycle"], "iteration": f["iteration"], "t_start_s": f["t_start_ns"] / 1e9,
        "t_end_s": f["t_end_ns"] / 1e9, "airtime_s": (f["t_end_ns"] - f["t_start_ns"]) / 1e9,
        "bytes_on_air": f["bytes_on_air"], "backoff_slots": f["backoff_slots"], "reached": f["reached"],
        "lost_to_traffic": f["lost_to_traffic"]}, columns=CHANNEL_FRAME_COLUMNS)
    return {"cycles": cycles, "frames": frames}


class Sweep(_OpenFile):
    """A sweep directory (or its results.sqlite; docs/SWEEPS.md): the results tables as
    DataFrames, read on first use, and the runs' own files (runs/rNNNNN/) on demand.

    .runs          one row per run: run, combination, seed, one column per axis (its value),
                   status, error, fingerprint, then every summary metric
    .combinations  one row per combination (the axis columns, runs, failed, distinct_runs,
                   per metric M_n, M_mean, M_sd, M_ci95_low, M_ci95_high)
    .pooled        the pooled statistics the report plots (grouping, axis columns, metric, ...)
    .summaries     one row per run with a summary.json: run, combination, seed, the axis
                   columns, then the summary's fields flattened with dots
                   (messages.dropped.random_loss, ...; per_robot left out)
    .axes          [(name, field, [value labels], zip group, unit)]
    .run(i)        the Run of run i's log (runs/rNNNNN/run.sqlite, with `sweep --db`)
    .concat(t)     one Run table (states, fates, ...) of every run with a log, with the
                   run's run, combination, seed and axis columns in front
    """

    def __init__(self, path, _db=None):
        p = pathlib.Path(path)
        if _db is None:
            results = logfile.check_sweep_dir(p) if p.is_dir() else p
            self._db = logfile.open_results(results)
        else:
            results, self._db = p, _db
        self.path = pathlib.Path(results)
        self.dir = self.path.parent
        from . import stats
        self.axes = stats.axes(self._db)
        self.axis_names = [a[0] for a in self.axes]
        cur = self._db.execute("SELECT * FROM sweep")
        self.info = dict(zip([d[0] for d in cur.description], cur.fetchone()))
        self.name = self.info.get("name")
        self._figure_data = {}

    @classmethod
    def from_connection(cls, db, path):
        """A Sweep on a connection that logfile.open_results returned (the report's)."""
        return cls(path, _db=db)

    def __repr__(self):
        return f"<Sweep {logfile.clip(self.name or '', 40)}: {len(self.axes)} axes, {self.path}>"

    def _frame(self, table):
        pd = _pandas()
        cur = self._db.execute(f"SELECT * FROM {table}")
        return pd.DataFrame.from_records(cur.fetchall(), columns=[d[0] for d in cur.description])

    @functools.cached_property
    def runs(self):
        return self._frame("runs")

    @functools.cached_property
    def combinations(self):
        return self._frame("combinations")

    @functools.cached_property
    def pooled(self):
        return self._frame("pooled")

    def _keys(self):
        return self.runs[["run", "combination", "seed"] + self.axis_names]

    def run_dir(self, run):
        """runs/rNNNNN/ of run number `run` (the runs table's run)."""
        return self.dir / "runs" / f"r{int(run):05d}"

    @functools.cached_property
    def summaries(self):
        pd = _pandas()
        rows = []
        for run in self.runs["run"].tolist():
            path = self.run_dir(run) / "summary.json"
            text = logfile._text_file(path, "a run's summary.json")
            if text is None:
                continue
            s = dict(logfile.parse_summary(path, text))
            s.pop("per_robot", None)
            rows.append(dict(pd.json_normalize(s, sep=".").iloc[0]) | {"run": run})
        flat = pd.DataFrame(rows, columns=None if rows else ["run"])
        keys = self._keys()
        flat = flat.drop(columns=[c for c in keys.columns if c != "run" and c in flat.columns])  # the summary's seed
        return keys.merge(flat, on="run", how="inner")

    def run(self, run):
        """The Run (load_run) of run number `run`'s log: FileNotFoundError (MissingFileError)
        if the sweep kept no logs (`dmpcsim sweep --db`)."""
        if run not in set(self.runs["run"].tolist()):
            raise KeyError(f"{self.path}: no run {run} in the runs table")
        return load_run(self.run_dir(run) / "run.sqlite")

    def concat(self, table, runs=None):
        """The Run property `table` ("states", "fates", "admm", ...) of the runs (numbers;
        default every run whose log exists), concatenated, with each run's run,
        combination, seed and axis columns in front. Categorical columns keep the
        categories of the first log (pandas unions differing ones into object)."""
        pd = _pandas()
        keys = self._keys().set_index("run", drop=False)
        if runs is None:
            runs = [r for r in keys.index.tolist() if (self.run_dir(r) / "run.sqlite").exists()]
        parts = []
        for r in runs:
            with self.run(r) as run:
                df = getattr(run, table)
            front = pd.DataFrame({c: np.repeat(keys.at[r, c], len(df)) for c in keys.columns})
            parts.append(pd.concat([front, df.reset_index(drop=True)], axis=1))
        if not parts:
            raise FileNotFoundError(f"{self.dir / 'runs'}: no run log (run the sweep with --db)")
        return pd.concat(parts, ignore_index=True)


def load_sweep(path):
    """A Sweep of a sweep directory or its results.sqlite (validated as report.py does)."""
    return Sweep(path)
