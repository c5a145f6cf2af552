"""The pandas loaders (issue #28): load_run and load_sweep on logfile.py's validated open,
checked against SQL of the same files (COUNT(*), sums, and the views of
eventlog/schema.sql column by column), their laziness, their errors, and the plot
functions on a caller's Axes. Logs made with the built dmpcsim (DMPCSIM, set by ctest;
else build/app/dmpcsim), a few simulated seconds each."""
import json
import os
import pathlib
import sqlite3
import subprocess
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(os.environ.get("DMPC_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(ROOT / "analysis"))

import dmpc_analysis  # noqa: E402
from dmpc_analysis import load_run, load_sweep, logfile, run_plots, sweep_plots  # noqa: E402
from log_copies import copy_with, damaged_copy  # noqa: E402

pd = pytest.importorskip("pandas")
DMPCSIM = os.environ.get("DMPCSIM", str(ROOT / "build" / "app" / "dmpcsim"))


def dmpcsim(*args):
    r = subprocess.run([DMPCSIM, *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """loss: decisions at the broadcast's instant (broadcasts.decisions); latency: decisions
    after a delay (arrivals); states: level states (edge_counts); wifi: a shared radio
    channel; summary: level summary (no rows)."""
    d = tmp_path_factory.mktemp("load")
    out = {}
    for name, scenario, extra in [("loss", "paper_loss10", ["--set", "duration_s=3"]),
                                  ("latency", "paper_latency", ["--set", "duration_s=2"]),
                                  ("states", "paper_loss10", ["--set", "duration_s=2", "--db-level", "states"]),
                                  ("wifi", "paper_wifi", ["--set", "duration_s=1"]),
                                  ("summary", "paper", ["--set", "duration_s=1", "--db-level", "summary"])]:
        out[name] = d / f"{name}.sqlite"
        dmpcsim("run", ROOT / "scenarios" / f"{scenario}.textproto", *extra, "--quiet", "--db", out[name])
    return out


def sql(log, q, *a):
    c = sqlite3.connect(log)
    c.execute("PRAGMA query_only = ON")
    return c.execute(q, a).fetchall()


def view(run, name, order=""):
    """A view of eventlog/schema.sql on the loader's own connection, as a DataFrame."""
    cur = run.db.execute(f"SELECT * FROM {name} {order}")
    return pd.DataFrame.from_records(cur.fetchall(), columns=[d[0] for d in cur.description])


def same_column(got, want, name):
    got = got.astype(object).where(got.notna(), None) if got.dtype.name == "category" else got
    g = np.array([None if (isinstance(v, float) and np.isnan(v)) or v is pd.NA else v for v in got], dtype=object)
    w = np.array([None if isinstance(v, float) and np.isnan(v) else v for v in want], dtype=object)
    assert len(g) == len(w), name
    bad = [i for i, (a, b) in enumerate(zip(g, w)) if not (a == b or (a is None and b is None))]
    assert not bad, f"{name}: row {bad[0]}: {g[bad[0]]!r} != {w[bad[0]]!r}"


# ---- against SQL counts and sums -------------------------------------------------------

def test_load_run_frames_match_sql_counts_and_sums(logs):
    log = logs["loss"]
    run = load_run(log)
    (n_states, x_sum), = sql(log, "SELECT count(*), sum(x_m) FROM states")
    assert list(run.states.columns) == ["t_s", "robot", "x_m", "y_m", "theta1_m_s", "theta2_m_s", "phi"]
    assert len(run.states) == n_states and run.states["x_m"].sum() == pytest.approx(x_sum, rel=1e-12)
    assert run.states["t_s"].tolist() == [r[0] / 1e9 for r in sql(log, "SELECT t_ns FROM states ORDER BY event_seq")]
    decisions = sql(log, "SELECT json_extract(j.value, '$[1]'), b.size_bytes FROM broadcasts b, json_each(b.decisions) j") \
        + sql(log, "SELECT a.fate, b.size_bytes FROM arrivals a JOIN broadcasts b ON b.event_seq = a.tx_seq")
    names = dict(sql(log, "SELECT fate, name FROM fates"))
    expected = {}
    for code, _ in decisions:
        expected[names[code]] = expected.get(names[code], 0) + 1
    assert len(run.fates) == len(decisions) > 1000
    assert {k: int(v) for k, v in run.fates["fate"].value_counts().items() if v} == expected
    assert int(run.fates["size_bytes"].sum()) == sum(s for _, s in decisions)
    (n_bc, bytes_bc), = sql(log, "SELECT count(*), sum(size_bytes) FROM broadcasts")
    sent = run.messages["fate"] == "sent"
    assert sent.sum() == n_bc and len(run.messages) == n_bc + len(decisions)
    assert int(run.messages.loc[sent, "size_bytes"].sum()) == bytes_bc
    assert {"t_s", "t_sent_s", "t_recv_s", "delay_s", "size_bytes"} <= set(run.messages.columns)
    (n_admm, primal), = sql(log, "SELECT count(*), sum(primal_residual_m_s) FROM admm")
    assert len(run.admm) == n_admm and run.admm["primal_residual_m_s"].sum() == pytest.approx(primal, rel=1e-12)
    assert run.admm["status"].dtype.name == "category"
    (n_cycles, neighbours), = sql(log, "SELECT count(*), sum(b) FROM records WHERE kind = 'cycle.begin'")
    assert len(run.robot_cycles) == n_cycles and int(run.robot_cycles["neighbours"].sum()) == neighbours
    delivered = sum(1 for code, _ in decisions if names[code] == "delivered")
    rc = run.robot_cycles
    assert int(rc[["beacons_received", "updates_received", "z_received"]].sum().sum()) == delivered
    (summary, text), = sql(log, "SELECT summary_json, scenario_text FROM run")
    assert isinstance(run.summary, dict) and run.scenario == text
    assert run.summary["robots"] == json.loads(summary)["robots"] == run.robot_count
    assert run.summary["messages"]["sent"] == int(json.loads(summary)["messages"]["sent"]) == n_bc


@pytest.mark.parametrize("name", ["loss", "latency"])
def test_messages_fates_and_robot_cycles_equal_the_views_column_by_column(logs, name):
    run = load_run(logs[name])
    if name == "latency":  # decisions after a delay: the arrivals table
        assert sql(logs[name], "SELECT count(*) FROM arrivals")[0][0] > 1000
    fates = view(run, "message_fates")
    assert list(run.fates.columns) == list(fates.columns)
    for c in fates.columns:
        same_column(run.fates[c], fates[c], f"fates.{c}")
    msgs = view(run, "messages m LEFT JOIN message_kinds k ON k.kind = m.kind",
                "ORDER BY m.event_seq").drop(columns=["kind", "payload", "event_seq"])
    msgs = msgs.rename(columns={"name": "kind", "id": "message_id"})
    assert len(run.messages) == len(msgs)
    same_column(run.messages["t_s"], msgs["t_ns"] / 1e9, "messages.t_s")
    same_column(run.messages["t_sent_s"], msgs["t_sent_ns"] / 1e9, "messages.t_sent_s")
    same_column(run.messages["t_recv_s"], msgs["t_recv_ns"] / 1e9, "messages.t_recv_s")
    for c in ["message_id", "kind", "src", "dst", "cycle", "iteration", "size_bytes", "fate", "delay_s"]:
        same_column(run.messages[c], msgs[c], f"messages.{c}")
    rc = view(run, "robot_cycles")
    assert list(run.robot_cycles.columns) == list(rc.columns)
    for c in rc.columns:
        same_column(run.robot_cycles[c], rc[c], f"robot_cycles.{c}")


def test_the_views_fallback_gives_the_same_frames(logs):
    """Where the decisions do not unpack as open_log's checks promise, the loaders read the
    views: the same DataFrames, dtypes and all."""
    fast = load_run(logs["latency"])
    slow = load_run(logs["latency"])
    slow.__dict__["_decisions"] = None
    for prop in ("messages", "fates", "robot_cycles"):
        pd.testing.assert_frame_equal(getattr(fast, prop), getattr(slow, prop), check_exact=True)


def test_level_states_robot_cycles_from_edge_counts_and_no_messages(logs):
    run = load_run(logs["states"])
    assert run.level == "states" and len(run.messages) == 0 and len(run.fates) == 0
    rc = view(run, "robot_cycles")
    assert len(rc) > 0 and rc["beacons_received"].sum() > 0
    for c in rc.columns:
        same_column(run.robot_cycles[c], rc[c], f"robot_cycles.{c}")
    assert len(run.states) == sql(logs["states"], "SELECT count(*) FROM states")[0][0]


def test_a_summary_level_log_gives_empty_frames_of_the_same_columns_and_dtypes(logs):
    empty, full = load_run(logs["summary"]), load_run(logs["wifi"])
    assert empty.level == "summary" and empty.summary["robots"] == 8
    for prop in ("states", "messages", "fates", "admm", "robot_cycles", "faults", "channel", "air_frames"):
        e, f = getattr(empty, prop), getattr(full, prop)
        assert len(e) == 0 and list(e.columns) == list(f.columns), prop
        assert [d.name for d in e.dtypes] == [d.name for d in f.dtypes], prop


# ---- categories from the log's own tables ----------------------------------------------

def test_fates_and_kinds_are_categoricals_of_the_logs_own_tables(logs, tmp_path):
    log = logs["loss"]
    run = load_run(log)
    fates = [r[0] for r in sql(log, "SELECT name FROM fates ORDER BY fate")]
    kinds = [r[0] for r in sql(log, "SELECT name FROM message_kinds ORDER BY kind")]
    for df in (run.fates, run.messages):
        assert df["fate"].dtype.name == "category" and df["kind"].dtype.name == "category"
        assert list(df["kind"].cat.categories) == kinds
    assert list(run.fates["fate"].cat.categories) == fates
    assert list(run.messages["fate"].cat.categories) == ["sent"] + fates
    assert run.fates["fate"].notna().all() and run.messages["kind"].notna().all()
    # A fate the simulator did not have when this was written: one more category.
    new = damaged_copy(log, tmp_path / "jammed.sqlite", [
        "INSERT INTO fates VALUES (200, 'jammed')",
        "UPDATE broadcasts SET decisions = replace(decisions, ',2]', ',200]') WHERE decisions LIKE '%,2]%'"])
    jammed = load_run(new)
    assert list(jammed.fates["fate"].cat.categories) == fates + ["jammed"]
    assert (jammed.fates["fate"] == "jammed").sum() == (run.fates["fate"] == "random_loss").sum() > 0
    assert (jammed.fates["fate"] == "random_loss").sum() == 0


# ---- laziness ----------------------------------------------------------------------------

def test_load_run_reads_no_table_and_each_frame_is_read_once_on_first_use(logs, monkeypatch):
    queries = []
    real = logfile.Connection.execute

    def recording(self, q, params=()):
        queries.append(" ".join(q.split()))
        return real(self, q, params)

    monkeypatch.setattr(logfile.Connection, "execute", recording)
    run = load_run(logs["loss"])
    assert not {"states", "messages", "fates", "admm", "robot_cycles", "_decisions", "_channel"} & set(run.__dict__)
    queries.clear()
    states = run.states
    assert queries and all("FROM states" in q for q in queries), queries
    assert run.states is states
    queries.clear()
    run.admm
    assert queries and not any("broadcasts" in q or "states" in q for q in queries), queries
    queries.clear()
    run.fates
    assert any("FROM broadcasts" in q for q in queries) and "messages" not in run.__dict__
    queries.clear()
    run.messages  # the decisions read for fates serve messages: no broadcasts again
    assert not any("broadcasts" in q for q in queries), queries
    queries.clear()
    run.fates, run.messages, run.states, run.admm
    assert queries == []


# ---- errors -----------------------------------------------------------------------------

def test_a_log_of_another_schema_version_names_both_versions(logs, tmp_path):
    old = copy_with(logs["loss"], tmp_path / "old.sqlite", "UPDATE run SET schema_version = 3")
    with pytest.raises(logfile.SchemaVersionError) as e:
        load_run(old)
    assert isinstance(e.value, ValueError) and isinstance(e.value, logfile.LogError)
    assert e.value.log_version == 3 and e.value.expected_version == logfile.SCHEMA_VERSION == 5
    assert "schema version 3" in str(e.value) and f"reads version {logfile.SCHEMA_VERSION}" in str(e.value)
    assert str(old) in str(e.value)


def test_a_missing_file_raises_file_not_found(tmp_path):
    for path in (tmp_path / "missing.sqlite", tmp_path / "no_dir" / "run.sqlite"):
        with pytest.raises(FileNotFoundError) as e:
            load_run(path)
        assert isinstance(e.value, logfile.LogError) and e.value.filename == str(path)
        assert str(e.value) == f"{path}: no such file"
    with pytest.raises(FileNotFoundError):
        load_sweep(tmp_path / "no_sweep")
    assert dmpc_analysis.MissingFileError is logfile.MissingFileError


def test_load_run_refuses_a_damaged_log_as_the_report_does(logs, tmp_path):
    bad = damaged_copy(logs["loss"], tmp_path / "bad.sqlite", ["UPDATE states SET robot = 77 WHERE event_seq = "
                                                             "(SELECT min(event_seq) FROM states)"])
    with pytest.raises(logfile.LogError, match="table states, column robot"):
        load_run(bad)


# ---- the channel -------------------------------------------------------------------------

def test_channel_and_air_frames_are_load_channels_frames(logs):
    run = load_run(logs["wifi"])
    ch = dmpc_analysis.load_channel(logs["wifi"])
    pd.testing.assert_frame_equal(run.channel, ch["cycles"])
    pd.testing.assert_frame_equal(run.air_frames, ch["frames"])
    (frames,), = sql(logs["wifi"], "SELECT count(*) FROM air_frames")
    assert len(run.air_frames) == frames > 0
    assert len(run.channel) == sql(logs["wifi"], "SELECT count(*) FROM channel_cycles")[0][0] > 0
    ideal = load_run(logs["loss"])
    assert len(ideal.channel) == 0 and len(ideal.air_frames) == 0


# ---- a sweep -----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    f = d / "s.textproto"
    f.write_text(f'name: "l"\nbase: "{ROOT / "scenarios" / "paper.textproto"}"\nset: "duration_s=1"\n'
                 'axes { field: "admm.n_max" values: ["1", "2"] name: "n_max" }\nseeds: 2\n')
    dmpcsim("sweep", f, "-j", "2", "--out", d / "out", "--db", "--quiet")
    return d / "out"


def test_load_sweep_runs_summaries_and_pooled_run_tables(sweep_dir):
    s = load_sweep(sweep_dir)
    c = sqlite3.connect(sweep_dir / "results.sqlite")
    assert len(s.runs) == c.execute("SELECT count(*) FROM runs").fetchone()[0] == 4
    assert len(s.combinations) == 2 and len(s.pooled) == c.execute("SELECT count(*) FROM pooled").fetchone()[0]
    assert [a[0] for a in s.axes] == ["n_max"] and s.name == "l"
    assert s.runs["n_max"].tolist() == [r[0] for r in c.execute("SELECT n_max FROM runs ORDER BY run")]
    sm = s.summaries
    assert len(sm) == 4 and list(sm.columns[:4]) == ["run", "combination", "seed", "n_max"]
    want = dict(c.execute("SELECT run, min_distance_m FROM runs"))
    assert dict(zip(sm["run"], sm["min_distance_m"])) == want
    assert "messages.sent" in sm.columns
    one = s.run(2)
    assert one.fingerprint == c.execute("SELECT fingerprint FROM runs WHERE run = 2").fetchone()[0]
    states = s.concat("states")
    counts = {r: sql(sweep_dir / "runs" / f"r{r:05d}" / "run.sqlite", "SELECT count(*) FROM states")[0][0]
              for r in range(4)}
    assert len(states) == sum(counts.values())
    assert states.groupby("run").size().to_dict() == counts
    assert (states.groupby("run")["n_max"].first() == s.runs.set_index("run")["n_max"]).all()
    fates = s.concat("fates", runs=[0, 3])
    assert sorted(fates["run"].unique()) == [0, 3] and fates["fate"].dtype.name == "category"
    with pytest.raises(KeyError):
        s.run(9)


# ---- plots on the caller's Axes ----------------------------------------------------------

@pytest.fixture
def plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    yield plt
    plt.close("all")


def test_each_run_plot_draws_into_the_given_axes(logs, plt):
    run = load_run(logs["loss"])
    fig, axs = plt.subplots(3, 3)
    a = axs.flat
    assert dmpc_analysis.plot_trajectories(run, ax=a[0]) is a[0]
    assert len(a[0].get_lines()) >= 2 * run.robot_count and a[0].get_xlabel() == "x [m]"
    assert dmpc_analysis.plot_theta(run, ax=a[1]) is a[1] and a[1].get_ylabel() == "θ [m/s]"
    assert dmpc_analysis.plot_min_distance(run, ax=a[2]) is a[2]
    t, d = run_plots.min_distance_data(run.db)
    np.testing.assert_array_equal(a[2].get_lines()[0].get_ydata(), d)
    assert dmpc_analysis.plot_max_phi(run, ax=a[3]) is a[3] and a[3].get_yscale() == "log"
    assert dmpc_analysis.plot_residuals(run, ax=a[4]) is a[4] and len(a[4].get_lines()) >= 2
    assert dmpc_analysis.plot_fates(run, ax=a[5]) is a[5]  # one Axes: the stacked panel only
    lost = {f for f in run.fates["fate"].unique() if f != "out_of_range"}
    assert len(a[5].collections) == len(lost) == 2
    pair = [a[6], a[7]]
    assert dmpc_analysis.plot_fates(run, ax=pair) is pair and a[7].get_lines()  # out_of_range below
    assert dmpc_analysis.plot_comm_graph(run, ax=a[8]) is a[8] and a[8].get_ylabel() == "edges"
    # ax=None: a figure of its own, every panel
    made = dmpc_analysis.plot_comm_graph(run)
    assert len(made) == 3 and made[0].figure is not fig


def test_plot_channel_draws_into_the_given_axes(logs, plt):
    run = load_run(logs["wifi"])
    fig, (a1, a2) = plt.subplots(2, 1)
    assert dmpc_analysis.plot_channel(run, ax=[a1, a2]) == [a1, a2]
    assert a1.collections and len(a2.get_lines()) == 2
    _, t, mean, _, _ = run_plots.channel.channel_data(run.db)["busy"]
    np.testing.assert_allclose(a1.get_lines()[0].get_ydata()[:-1], 100 * mean)


def test_plot_sweep_draws_into_the_given_axes(sweep_dir, plt):
    s = load_sweep(sweep_dir)
    fig, ax = plt.subplots()
    assert dmpc_analysis.plot_sweep(s, y="min_distance_m", x="n_max", ax=ax) is ax
    assert ax.get_xlabel().startswith("n_max") and ax.get_ylabel() == "min pairwise distance [m]"
    means = ax.get_lines()[0].get_ydata()
    c = sqlite3.connect(sweep_dir / "results.sqlite")
    want = [r[0] for r in c.execute("SELECT min_distance_m_mean FROM combinations ORDER BY n_max")]
    np.testing.assert_allclose(means, want, rtol=1e-12)
    assert sweep_plots.panel_count(s, "min_distance_m", "n_max") == 1


def test_the_report_draws_with_the_same_plot_functions(logs, tmp_path, monkeypatch):
    calls = []
    real = dict(run_plots._ALL_FIGURES)
    for name, fig in real.items():
        def wrapped(run, ax=None, _fn=fig[2], _name=name):
            calls.append(_name)
            return _fn(run, ax=ax)
        monkeypatch.setitem(run_plots._ALL_FIGURES, name, (fig[0], fig[1], wrapped))
    run_plots.report(logs["wifi"], tmp_path / "rep")
    assert calls == [f[0] for f in run_plots.FIGURES] + ["channel"]


# ---- the decisions check of open_log: the Python proof and the SQL it stands in for ------

DECISIONS_SQL = ("SELECT count(*) FROM broadcasts b, json_each(b.decisions) j WHERE b.decisions IS NOT NULL AND NOT "
                 "coalesce(json_type(j.value) = 'array' AND json_array_length(j.value) = 2 AND "
                 "json_type(j.value, '$[0]') = 'integer' AND json_extract(j.value, '$[0]') BETWEEN 0 AND 7 AND "
                 "json_type(j.value, '$[1]') = 'integer' AND json_extract(j.value, '$[1]') IN (SELECT fate FROM fates), 0)")


@pytest.mark.parametrize("text, sound", [
    ("[[1,0],[2,1]]", True), ("[ [1 , 0] ,\n[2,1] ]", True), ("[]", True), ("[[-0,1]]", True),
    ("[[1],[2,3,4]]", False),           # as many numbers as pairs, in the wrong arrays
    ("[[1,0],[2,1,3]]", False), ("[[1,0.0]]", False), ("[[1,true]]", False), ("[[8,0]]", False),
    ("[[1,99]]", False), ("[[-1,0]]", False), ("[[1,[0]]]", False), ('[[1,"0"]]', False),
    ("[[12345678901234567890,0]]", False), ("[{\"0\":1,\"1\":0}]", False)])
def test_the_python_proof_of_the_decisions_agrees_with_the_sql_check(logs, tmp_path, text, sound):
    """open_log proves broadcasts.decisions sound in Python where it can (logfile._decisions_proven)
    and leaves the rest to the SQL check: it never proves what the SQL refuses, and for these
    cases proves what the SQL accepts."""
    bad = damaged_copy(logs["loss"], tmp_path / "d.sqlite", [
        f"UPDATE broadcasts SET decisions = '{text}' WHERE event_seq = (SELECT min(event_seq) FROM broadcasts)"])
    assert (sql(bad, DECISIONS_SQL)[0][0] == 0) == sound
    raw = sqlite3.connect(bad)
    conn = logfile.Connection(raw, str(bad), logfile._Budget(float("inf")))
    assert logfile._decisions_proven(conn, 8) == sound
    if sound:
        assert load_run(bad).robot_count == 8
    else:
        with pytest.raises(logfile.LogError, match="table broadcasts, column decisions, row event_seq = "):
            load_run(bad)
