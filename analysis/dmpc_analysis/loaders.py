"""pandas loaders for a run log and a sweep directory (issue #28), on logfile.py's
validated, read-only open (issue #30): a log from elsewhere is refused with a LogError
before anything is read.

    from dmpc_analysis import load_run, load_sweep
    run = load_run("run.sqlite")
    run.states          # t_s, robot, x_m, y_m, theta1_m_s, theta2_m_s, phi
    run.fates           # one row per receiver decision; fate and kind categorical
    plot_theta(run, ax=ax)
    ch = load_channel("run.sqlite")   # a shared radio channel: {"cycles": ..., "frames": ...}

Each DataFrame is read on first use (one query of the log's base tables, through the
views of eventlog/schema.sql that logfile.py creates), then kept. Columns carry their
unit in their name (`_s`, `_m`, `_m_s`, `_bytes`) as the log's views do; fates and
message kinds are pandas Categoricals whose categories are the log's own `fates` and
`message_kinds` tables in code order, so that a fate added to the simulator is one more
category, not an error.
"""
import functools
import pathlib

import numpy as np

from . import logdata, logfile


def _pandas():
    import pandas as pd  # imported on use: the report itself does not need pandas
    return pd


class Run:
    """One run log: lazily read DataFrames, the summary (dict) and the scenario (text)."""

    def __init__(self, path):
        self.path = pathlib.Path(path)
        self._db = logfile.open_log(path)
        row = self._db.run
        self.summary = row["summary"] or {}
        self.scenario = row["scenario_text"]
        self.name = row["scenario_name"]
        self.seed = row["seed"]
        self.status = row["status"]
        self.level = row["db_level"]
        self.robot_count = self._db.robots
        self.fate_names = list(logdata.fate_names(self._db).values())
        self.kind_names = list(logdata.kind_names(self._db).values())

    def close(self):
        self._db.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __repr__(self):
        return f"<Run {self.path.name}: {logfile.clip(self.name or '', 40)}, seed {self.seed}, {self.robot_count} robots>"

    def _frame(self, sql, params=()):
        pd = _pandas()
        cur = self._db.execute(sql, params)
        cols = [d[0] for d in cur.description]
        return pd.DataFrame.from_records(cur.fetchall(), columns=cols)

    def _categorical(self, df, col, names):
        pd = _pandas()
        df[col] = pd.Categorical(df[col], categories=names)
        return df

    @functools.cached_property
    def robots(self):
        """robot, x0_m, y0_m, radius_m."""
        return self._frame("SELECT robot, x0_m, y0_m, radius_m FROM robots ORDER BY robot")

    @functools.cached_property
    def states(self):
        """Every plant sample: t_s, robot, x_m, y_m, theta1_m_s, theta2_m_s, phi (time order)."""
        return self._frame("SELECT t_ns / 1e9 AS t_s, robot, x_m, y_m, theta1_m_s, theta2_m_s, phi "
                           "FROM states ORDER BY event_seq")

    @functools.cached_property
    def messages(self):
        """Every message record: the broadcasts (dst NaN, fate 'sent') and the receiver
        decisions. t_s (when it happened), message_id, kind, src, dst, cycle, iteration,
        t_sent_s, t_recv_s, size_bytes, fate, delay_s."""
        df = self._frame(
            "SELECT m.t_ns / 1e9 AS t_s, m.id AS message_id, k.name AS kind, m.src, m.dst, m.cycle, m.iteration, "
            "m.t_sent_ns / 1e9 AS t_sent_s, m.t_recv_ns / 1e9 AS t_recv_s, m.size_bytes, m.fate, m.delay_s "
            "FROM message_rows m LEFT JOIN message_kinds k ON k.kind = m.kind ORDER BY m.event_seq")
        self._categorical(df, "kind", self.kind_names)
        return self._categorical(df, "fate", ["sent"] + self.fate_names)

    @functools.cached_property
    def fates(self):
        """One row per receiver decision (the message_fates view): message_id, kind, src,
        dst, cycle, iteration, t_sent_s, t_recv_s, delay_s, size_bytes, fate."""
        df = self._frame("SELECT message_id, kind, src, dst, cycle, iteration, t_sent_s, t_recv_s, delay_s, "
                         "size_bytes, fate FROM message_fates")
        self._categorical(df, "kind", self.kind_names)
        return self._categorical(df, "fate", self.fate_names)

    @functools.cached_property
    def admm(self):
        """One row per robot and ADMM iteration: cycle, iteration, robot, t_s,
        primal_residual_m_s, dual_residual_m_s, cost, status (categorical),
        solver_iterations, solve_time_s."""
        df = self._frame("SELECT cycle, iteration, robot, t_s, primal_residual_m_s, dual_residual_m_s, cost, status, "
                         "solver_iterations, solve_time_s FROM residuals ORDER BY cycle, iteration, robot")
        df["status"] = df["status"].astype("category")
        return df

    @functools.cached_property
    def robot_cycles(self):
        """The robot_cycles view (docs/EVENTLOG.md, "Per-robot views")."""
        df = self._frame("SELECT * FROM robot_cycles")
        df["end_reason"] = df["end_reason"].astype("category")
        return df

    @functools.cached_property
    def faults(self):
        """The scripted faults: t_s, kind, a, b (the topology table)."""
        return self._frame("SELECT t_ns / 1e9 AS t_s, kind, a, b FROM topology ORDER BY t_ns, event_seq")


def load_run(path):
    """A Run (validated: logfile.LogError if the file is not a sound dmpcsim log)."""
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
    from . import channel
    pd = _pandas()
    db = logfile.open_log(path)
    try:
        dt = channel.period_ns(db) or 0
        c = pd.DataFrame.from_records(channel.samples(db), columns=list(channel.SAMPLE_COLUMNS))
        cycles = pd.DataFrame({
            "cycle": c["cycle"].astype("int64"), "robot": c["robot"].astype("int64"),
            "t_start_s": (c["cycle"] * dt / 1e9).astype(float), "t_end_s": (c["t_end_ns"] / 1e9).astype(float),
            "busy_s": (c["busy_ns"] / 1e9).astype(float), "busy_fraction": c["busy_fraction"].astype(float),
            "frames_sent": c["frames_sent"].astype("int64"), "frames_collided": c["frames_collided"].astype("int64"),
            "rx_lost_to_traffic": c["rx_lost_to_traffic"].astype("int64")}, columns=CHANNEL_CYCLE_COLUMNS)
        f = pd.DataFrame.from_records(channel.frames(db), columns=list(channel.FRAME_COLUMNS))
        names = logdata.kind_names(db)
        frames = pd.DataFrame({
            "message_id": f["message_id"].astype("int64"), "src": f["src"].astype("int64"),
            "kind": pd.Categorical([names.get(k) for k in f["kind"]], categories=list(names.values())),
            "cycle": f["cycle"].astype("int64"), "iteration": f["iteration"].astype("int64"),
            "t_start_s": (f["t_start_ns"] / 1e9).astype(float), "t_end_s": (f["t_end_ns"] / 1e9).astype(float),
            "airtime_s": ((f["t_end_ns"] - f["t_start_ns"]) / 1e9).astype(float),
            "bytes_on_air": f["bytes_on_air"].astype("int64"), "backoff_slots": f["backoff_slots"].astype("int64"),
            "reached": f["reached"].astype("int64"), "lost_to_traffic": f["lost_to_traffic"].astype("int64")},
            columns=CHANNEL_FRAME_COLUMNS)
    finally:
        db.close()
    return {"cycles": cycles, "frames": frames}


class Sweep:
    """A sweep directory (or its results.sqlite): runs, combinations and pooled as
    DataFrames, axes as [(name, field, labels, zip, unit)], and the sweep's row."""

    def __init__(self, path):
        p = pathlib.Path(path)
        results = logfile.check_sweep_dir(p) if p.is_dir() else p
        self.path = results
        self._db = logfile.open_results(results)
        from . import sweep_plots
        self.axes = sweep_plots.axes(self._db)
        cur = self._db.execute("SELECT * FROM sweep")
        self.info = dict(zip([d[0] for d in cur.description], cur.fetchone()))
        self.name = self.info.get("name")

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

    def close(self):
        self._db.close()


def load_sweep(path):
    """A Sweep of a sweep directory or its results.sqlite (validated as report.py does)."""
    return Sweep(path)


# ---- plots on a Run, into an axes of the caller's -----------------------------------

def _axes(ax):
    if ax is None:
        import matplotlib.pyplot as plt
        _, ax = plt.subplots()
    return ax


def plot_theta(run, ax=None):
    """θ1 solid and θ2 dashed per robot, stepwise, in m/s."""
    ax = _axes(ax)
    for robot, g in run.states.groupby("robot"):
        line, = ax.step(g["t_s"], g["theta1_m_s"], where="post", lw=1, label=f"robot {robot}")
        ax.step(g["t_s"], g["theta2_m_s"], where="post", lw=1, ls="--", color=line.get_color())
    ax.set_xlabel("t [s]")
    ax.set_ylabel("θ [m/s]")
    return ax


def min_distance(run):
    """(t_s, min pairwise distance [m]) at the sample times every robot has."""
    s = run.states
    n = run.robot_count
    t, d = [], []
    for ts, g in s.groupby("t_s"):
        if len(g) != n or g["robot"].nunique() != n:
            continue
        p = g[["x_m", "y_m"]].to_numpy()
        dist = np.sqrt(((p[:, None, :] - p[None, :, :]) ** 2).sum(-1))
        dist[np.diag_indices(n)] = np.inf
        t.append(ts)
        d.append(dist.min() if n > 1 else np.nan)
    return np.array(t), np.array(d)


def plot_min_distance(run, ax=None):
    ax = _axes(ax)
    t, d = min_distance(run)
    ax.plot(t, d, lw=1.2, label="min pairwise distance")
    r = float(run.robots["radius_m"].iloc[0])
    ax.axhline(2 * r, color="r", ls="--", lw=1, label=f"2r = {2 * r:g} m")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("distance [m]")
    return ax


def plot_residuals(run, ax=None):
    """Per cycle, the largest primal and dual residual after each robot's last iteration."""
    ax = _axes(ax)
    a = run.admm
    last = a.loc[a.groupby(["cycle", "robot"])["iteration"].idxmax()]
    per = last.groupby("cycle").agg(t_s=("t_s", "min"), primal=("primal_residual_m_s", "max"),
                                    dual=("dual_residual_m_s", "max"))
    ax.semilogy(per["t_s"], per["primal"], lw=1, label="primal")
    ax.semilogy(per["t_s"], per["dual"], lw=1, ls="--", label="dual")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("residual [m/s]")
    return ax


def plot_fates(run, ax=None, bin_s=1.0):
    """Receiver decisions per bin, stacked by fate (every category of the log's fates
    table that occurs), out_of_range left out (not a loss)."""
    ax = _axes(ax)
    t = run.messages.loc[run.messages["fate"] != "sent", ["t_s", "fate"]]
    t = t[t["fate"] != "out_of_range"]
    counts = t.assign(b=(t["t_s"] // bin_s).astype(int)).groupby(["b", "fate"], observed=True).size().unstack(fill_value=0)
    if len(counts):
        cols = [c for c in run.fate_names if c in counts.columns]
        ax.stackplot(counts.index * bin_s, *[counts[c] for c in cols], labels=cols, step="post",
                     colors=[logdata.fate_color(c, code=run.fate_names.index(c)) for c in cols])
    ax.set_xlabel(f"t [s] ({bin_s:g} s bins)")
    ax.set_ylabel("decisions per bin")
    return ax
