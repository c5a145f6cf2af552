"""The shared radio channel in the analysis (network.channel.mac "dcf"; docs/CHANNEL.md): the
report's figure `channel` and the summary's channel rows, load_channel, the collision loss
per cycle at level full against level states, the checks of the channel's records on open,
and the viewer's channel data (tests/test_replay.py opens the page). Logs made with the
built dmpcsim (DMPCSIM, set by ctest; else build/app/dmpcsim): scenarios/paper_wifi.textproto
for 2 s at levels full, states and summary, and scenarios/paper.textproto (the ideal
channel) for 2 s. Every expectation is an independent SQL query of the same log, through
the log's own views (air_frames, channel_cycles, message_fates, message_counts)."""
import base64
import json
import os
import pathlib
import sqlite3
import subprocess
import sys
from collections import defaultdict

import numpy as np
import pytest

ROOT = pathlib.Path(os.environ.get("DMPC_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(ROOT / "analysis"))

from dmpc_analysis import channel, load_channel, loaders, logfile, replay, run_plots  # noqa: E402
from log_copies import copy_with, damaged_copy  # noqa: E402

DMPCSIM = os.environ.get("DMPCSIM", str(ROOT / "build" / "app" / "dmpcsim"))
DT_NS = 100_000_000  # paper_wifi's timing.dt_s
AIR_DECIDED = "('delivered', 'collision', 'preamble_missed', 'half_duplex', 'below_sensitivity')"


def dmpcsim(*args):
    r = subprocess.run([DMPCSIM, *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("channel")
    out = {}
    for name, scenario, level in (("full", "paper_wifi", "full"), ("states", "paper_wifi", "states"),
                                  ("summary", "paper_wifi", "summary"), ("ideal", "paper", "full")):
        out[name] = d / f"{name}.sqlite"
        dmpcsim("run", ROOT / "scenarios" / f"{scenario}.textproto", "--set", "duration_s=2", "--quiet",
                "--db", out[name], "--db-level", level)
    return out


@pytest.fixture(scope="module")
def reports(logs, tmp_path_factory):
    """run_plots.report of each log (this tree's analysis; `dmpcsim report` runs the built one's)."""
    return {name: (d, run_plots.report(log, d)) for name, log in logs.items()
            for d in [tmp_path_factory.mktemp(f"report-{name}")]}


def sql(log, q, *a):
    c = sqlite3.connect(f"file:{log}?mode=ro", uri=True)
    try:
        return c.execute(q, a).fetchall()
    finally:
        c.close()


def summary_channel(log):
    return logfile.parse_summary(log, sql(log, "SELECT summary_json FROM run")[0][0])["channel"]


def dec(e):
    return np.frombuffer(base64.b64decode(e["b"]), dtype="<" + e["t"])


# ---- the report's figure and table ------------------------------------------------------

def test_channel_figure_is_drawn_for_a_channel_log_at_levels_full_and_states(reports, logs):
    for name in ("full", "states"):
        out, data = reports[name]
        for ext in ("png", "svg"):
            assert (out / f"channel.{ext}").stat().st_size > 5000, (name, ext)
        html = (out / "index.html").read_text()
        assert "channel.png" in html and "<figcaption>Shared radio channel per MPC cycle" in html
        assert "channel" in data and data["notes"] == []
        c = summary_channel(logs[name])
        assert c["frames"] > 0 and 0 < c["collision_loss"] < 0.5
        assert f"<th>collision loss (collision + preamble_missed, of the air-decided decisions)</th><td>" \
               f"{100 * c['collision_loss']:.3g} %</td>" in html
        assert f"<th>channel busy fraction (mean over robots)</th><td>{100 * c['busy_fraction_mean']:.3g} %</td>" in html
        assert f"<th>half-duplex loss</th><td>{100 * c['half_duplex_loss']:.3g} %</td>" in html
        assert f"<th>frames on the air</th><td>{c['frames']}</td>" in html and "dcf, 802.11p 6 Mb/s" in html


def test_no_channel_figure_or_rows_for_a_log_of_the_ideal_channel(reports, logs):
    out, data = reports["ideal"]
    assert not (out / "channel.png").exists() and not (out / "channel.svg").exists()
    assert "channel" not in data and data["notes"] == []
    html = (out / "index.html").read_text()
    assert "channel.png" not in html and "collision loss" not in html and "frames on the air" not in html
    assert {n for n in data if n not in ("notes", "replay")} == {n for n, _, _ in run_plots.FIGURES}
    assert not channel.has_channel(run_plots.open_log(logs["ideal"]))


def test_a_summary_log_of_a_channel_run_names_the_level_the_figure_needs(reports):
    out, data = reports["summary"]
    assert not (out / "channel.png").exists()
    notes = dict(data["notes"])
    assert "needs a log of level 'states' or 'full'" in notes["channel"]
    assert "collision loss" in (out / "index.html").read_text()  # the summary's figures are in the table


def test_channel_figure_data_are_the_logs_busy_fractions_and_collision_loss(reports, logs):
    log = logs["full"]
    d = reports["full"][1]["channel"]
    cycles, t, mean, lo, hi = d["busy"]
    want = sql(log, "SELECT cycle, avg(busy_fraction), min(busy_fraction), max(busy_fraction) FROM channel_cycles "
                    "GROUP BY cycle ORDER BY cycle")
    assert len(want) == 20 and cycles.tolist() == [r[0] for r in want]
    np.testing.assert_allclose(t, [r[0] * DT_NS / 1e9 for r in want], rtol=0, atol=1e-12)
    for k, col in ((1, mean), (2, lo), (3, hi)):
        np.testing.assert_allclose(col, [r[k] for r in want], rtol=1e-12)
    lc, tl, coll, half, decided = d["loss"]
    per = defaultdict(lambda: [0, 0, 0])
    for cycle, fate, n in sql(log, f"SELECT cycle, fate, count(*) FROM message_fates WHERE fate IN {AIR_DECIDED} "
                                   "GROUP BY cycle, fate"):
        per[cycle][0] += n
        per[cycle][1] += n * (fate in ("collision", "preamble_missed"))
        per[cycle][2] += n * (fate == "half_duplex")
    assert lc.tolist() == sorted(per) and decided.tolist() == [per[c][0] for c in sorted(per)]
    assert coll.tolist() == [per[c][1] / per[c][0] for c in sorted(per)]
    assert half.tolist() == [per[c][2] / per[c][0] for c in sorted(per)]
    assert max(coll) > 0, "the check needs a cycle with a collision loss"


def test_collision_loss_per_cycle_at_level_full_equals_level_states_and_the_summarys(logs):
    full = channel.channel_data(run_plots.open_log(logs["full"]))
    states = channel.channel_data(run_plots.open_log(logs["states"]))
    assert full["dt_s"] == states["dt_s"] == DT_NS / 1e9
    for a, b in zip(full["loss"], states["loss"]):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(full["busy"], states["busy"]):
        np.testing.assert_array_equal(a, b)
    assert np.nanmax(full["loss"][2]) > 0 and len(full["loss"][0]) == 20
    # over the run, the summary's figures (study/run/src/summary_channel.cpp)
    c = summary_channel(logs["full"])
    for d in (full, states):
        assert d["collision_loss"] == pytest.approx(c["collision_loss"], rel=1e-12)
        assert d["half_duplex_loss"] == pytest.approx(c["half_duplex_loss"], rel=1e-12)
    # and the counts behind them are the level's own: edge_counts (message_counts) at level states
    (lost,), = sql(logs["states"], "SELECT sum(m.messages) FROM message_counts m JOIN fates f ON f.fate = m.fate "
                                   "WHERE f.name IN ('collision', 'preamble_missed')")
    assert lost == round(np.nansum(states["loss"][2] * states["loss"][4])) > 0


# ---- load_channel -------------------------------------------------------------------

def test_load_channel_columns_and_frames_sent_per_cycle_are_the_frames_starting_in_it(logs):
    ch = load_channel(logs["full"])
    cycles, frames = ch["cycles"], ch["frames"]
    assert list(cycles.columns) == loaders.CHANNEL_CYCLE_COLUMNS == [
        "cycle", "robot", "t_start_s", "t_end_s", "busy_s", "busy_fraction", "frames_sent", "frames_collided",
        "rx_lost_to_traffic"]
    assert list(frames.columns) == loaders.CHANNEL_FRAME_COLUMNS == [
        "message_id", "src", "kind", "cycle", "iteration", "t_start_s", "t_end_s", "airtime_s", "bytes_on_air",
        "backoff_slots", "reached", "lost_to_traffic"]
    assert len(cycles) == 20 * 8 == sql(logs["full"], "SELECT count(*) FROM channel_cycles")[0][0]
    (n_frames,), = sql(logs["full"], "SELECT count(*) FROM air_frames")
    assert len(frames) == n_frames == sql(logs["full"], "SELECT count(*) FROM broadcasts")[0][0]
    assert (cycles["t_end_s"] - cycles["t_start_s"]).round(12).eq(DT_NS / 1e9).all()
    np.testing.assert_allclose(cycles["busy_s"], cycles["busy_fraction"] * DT_NS / 1e9, rtol=1e-9)
    assert frames["t_start_s"].is_monotonic_increasing and (frames["airtime_s"] > 0).all()
    assert list(frames["kind"].cat.categories) == [r[0] for r in sql(logs["full"], "SELECT name FROM message_kinds ORDER BY kind")]
    # frames_sent, summed over the robots, per cycle: the frames whose start falls in the cycle
    sent = cycles.groupby("cycle")["frames_sent"].sum()
    bounds = cycles.groupby("cycle")[["t_start_s", "t_end_s"]].first()
    starts = frames["t_start_s"].to_numpy()
    in_cycle = [int(((starts >= a) & (starts < b)).sum()) for a, b in bounds.itertuples(index=False)]
    assert sent.tolist() == in_cycle and sum(in_cycle) == n_frames
    want = dict(sql(logs["full"], f"SELECT t_start_ns / {DT_NS}, count(*) FROM air_frames GROUP BY 1"))
    assert sent.to_dict() == want
    # and per robot
    per = frames.groupby([(frames["t_start_s"] * 1e9).round().astype("int64") // DT_NS, "src"]).size()
    assert cycles.set_index(["cycle", "robot"])["frames_sent"].loc[per.index].tolist() == per.tolist()
    assert cycles["frames_collided"].sum() == (frames["lost_to_traffic"] > 0).sum() > 0


def test_load_channel_at_level_states_has_the_cycles_and_no_frames_and_the_ideal_channel_nothing(logs):
    full = load_channel(logs["full"])
    states = load_channel(logs["states"])
    import pandas as pd
    pd.testing.assert_frame_equal(states["cycles"], full["cycles"])
    assert len(states["frames"]) == 0 and list(states["frames"].columns) == loaders.CHANNEL_FRAME_COLUMNS
    ideal = load_channel(logs["ideal"])
    assert len(ideal["cycles"]) == len(ideal["frames"]) == 0
    assert list(ideal["cycles"].columns) == loaders.CHANNEL_CYCLE_COLUMNS


def test_load_channel_refuses_a_missing_or_invalid_file_with_a_log_error(logs, tmp_path):
    with pytest.raises(logfile.LogError, match="no such file"):
        load_channel(tmp_path / "missing.sqlite")
    (tmp_path / "text.sqlite").write_text("not a log")
    with pytest.raises(logfile.LogError, match="not an SQLite file"):
        load_channel(tmp_path / "text.sqlite")
    other = sqlite3.connect(tmp_path / "other.sqlite")
    other.execute("CREATE TABLE t (x)")
    other.commit()
    other.close()
    with pytest.raises(logfile.LogError, match="neither a dmpcsim event log"):
        load_channel(tmp_path / "other.sqlite")


@pytest.mark.parametrize("kind,sql_set,column", [
    ("air.frame", "c = t_ns + 1", "c"),                      # a frame that ends before it starts
    ("air.frame", "robot = NULL", "robot"),                 # no sender
    ("air.frame", "b = (9 << 56) | (b & 72057594037927935)", "b"),  # a message kind the log does not have
    ("channel.sample", "a = -1", "a"),                      # a cycle below 0
    ("channel.sample", "v0 = NULL", "v0"),                  # no busy fraction
    ("channel.sample", "c = 'x'", "c"),                     # frames_sent not an integer
])
def test_a_damaged_channel_record_is_refused_naming_table_column_and_row(logs, tmp_path, kind, sql_set, column):
    bad = damaged_copy(logs["full"], tmp_path / "bad.sqlite",
                       [f"UPDATE records SET {sql_set} WHERE seq = (SELECT min(seq) FROM records WHERE kind = '{kind}')"])
    (seq,), = sql(logs["full"], f"SELECT min(seq) FROM records WHERE kind = '{kind}'")
    with pytest.raises(logfile.LogError, match=f"table records, column {column}, row seq = {seq}:"):
        load_channel(bad)


def test_a_bad_channel_object_in_the_summary_is_refused(logs, tmp_path):
    bad = copy_with(logs["full"], tmp_path / "bad.sqlite",
                    "UPDATE run SET summary_json = json_set(summary_json, '$.channel.collision_loss', 'lots')")
    with pytest.raises(logfile.LogError, match="field channel.collision_loss is not a number"):
        run_plots.open_log(bad)


# ---- the viewer's data --------------------------------------------------------------

def frames_of(d):
    """The page's frames, decoded as the page decodes them: rows (src, kind, iteration,
    t_start_ns, t_end_ns, lost_to_traffic)."""
    f = d["channel"]["frames"]
    t0 = np.cumsum(dec(f["dt0"]).astype(np.int64))
    return list(zip(dec(f["src"]).tolist(), dec(f["kind"]).tolist(), dec(f["iter"]).tolist(), t0.tolist(),
                    (t0 + dec(f["dur"]).astype(np.int64)).tolist(), dec(f["lost"]).tolist()))


SQL_FRAMES = ("SELECT src, kind, iteration, t_start_ns, t_end_ns, lost_to_traffic FROM air_frames "
              "ORDER BY t_start_ns, event_seq")


def test_the_viewer_data_contain_every_frame_and_the_busy_fraction_per_cycle(logs):
    d = replay.replay_data(run_plots.open_log(logs["full"]))
    assert d["meta"]["mode"] == "detail"
    want = sql(logs["full"], SQL_FRAMES)
    assert frames_of(d) == want and len(want) > 1000
    assert d["meta"]["channel"] == {"frames_total": len(want), "frames_kept": len(want), "frame_stride": 1,
                                    "frames_until_s": None, "level": "full"}
    busy = sql(logs["full"], "SELECT avg(busy_fraction), min(busy_fraction), max(busy_fraction) FROM channel_cycles "
                             "WHERE cycle IN (SELECT a FROM records WHERE kind = 'cycle.begin') GROUP BY cycle ORDER BY cycle")
    for k, name in enumerate(("busy_mean", "busy_min", "busy_max")):
        np.testing.assert_allclose(dec(d["channel"][name]), [r[k] for r in busy], rtol=1e-6)  # float32
    # level states: the busy fraction, no frames; the ideal channel: nothing of it
    s = replay.replay_data(run_plots.open_log(logs["states"]))
    assert "frames" not in s["channel"] and s["meta"]["channel"]["frames_total"] == 0
    assert s["meta"]["channel"]["level"] == "states"
    np.testing.assert_array_equal(dec(s["channel"]["busy_mean"]), dec(d["channel"]["busy_mean"]))
    i = replay.replay_data(run_plots.open_log(logs["ideal"]))
    assert "channel" not in i and "channel" not in i["meta"]


def test_beyond_their_room_the_page_keeps_the_frames_of_one_cycle_in_k_and_says_so(logs):
    db = run_plots.open_log(logs["full"])
    everything = replay.replay_data(db)
    room = len(__import__("json").dumps(everything["channel"]["frames"]))
    # a budget too small for the page: the frames get their floor (FRAME_FLOOR of it), room for some of them
    d = replay.replay_data(db, "aggregated", budget_bytes=int(room / 3 / replay.FRAME_SHARE))
    meta = d["meta"]["channel"]
    k = meta["frame_stride"]
    assert k in replay.FRAME_STRIDES and k > 1 and meta["frames_until_s"] is None
    want = sql(logs["full"], f"SELECT src, kind, iteration, t_start_ns, t_end_ns, lost_to_traffic FROM air_frames "
                             f"WHERE cycle % {k} = 0 ORDER BY t_start_ns, event_seq")
    assert frames_of(d) == want and meta["frames_kept"] == len(want) < meta["frames_total"]
    # the tightest budget: the largest stride, and then only the earliest frames that fit
    d = replay.replay_data(db, "aggregated", budget_bytes=2000)
    meta = d["meta"]["channel"]
    assert meta["frame_stride"] == replay.FRAME_STRIDES[-1] and meta["frames_until_s"] is not None
    assert frames_of(d) == sql(logs["full"], SQL_FRAMES.replace("ORDER", "WHERE cycle % 1000 = 0 ORDER"))[:meta["frames_kept"]]


def test_the_robots_channel_figures_in_the_page_are_the_logs_per_kept_cycle_also_pooled_over_blocks(logs):
    db = run_plots.open_log(logs["full"])
    d = replay.replay_data(db)
    n = d["meta"]["robots"]
    rows = sql(logs["full"], "SELECT cycle, robot, busy_fraction, frames_sent, frames_collided, rx_lost_to_traffic "
                             "FROM channel_cycles WHERE cycle IN (SELECT a FROM records WHERE kind = 'cycle.begin') "
                             "ORDER BY cycle, robot")
    cycles = sorted({r[0] for r in rows})
    assert len(rows) == len(cycles) * n and sum(r[4] for r in rows) > 0
    a = np.array([r[2:] for r in rows], dtype=float).reshape(len(cycles), n, 4)
    names = ("robot_busy", "robot_sent", "robot_collided", "robot_rx_lost")
    np.testing.assert_allclose(dec(d["channel"]["robot_busy"]).reshape(-1, n), a[:, :, 0], rtol=1e-6)  # float32
    for k, name in enumerate(names[1:], 1):
        np.testing.assert_array_equal(dec(d["channel"][name]).reshape(-1, n), a[:, :, k], name)
    # a budget that leaves room only for aggregates over blocks of k cycles: the block's mean busy
    # fraction and summed counts, and the page within the budget
    agg = replay.replay_data(db, "aggregated")
    per_cycle = len(json.dumps(agg)) - len(json.dumps(agg["channel"].pop("frames")))  # the mode is chosen without them
    budget = int((replay.TEMPLATE_BYTES + per_cycle) / (1 - replay.FRAME_FLOOR)) - 100
    s = replay.replay_data(db, "auto", budget_bytes=budget)
    k = s["meta"]["cycle_stride"]
    assert k > 1 and len(json.dumps(s)) + replay.TEMPLATE_BYTES <= budget
    e = s["channel"]["robot_busy"]
    assert e["t"] == "q2"
    q = np.frombuffer(base64.b64decode(e["b"]), dtype="<u2").astype(float)
    busy = np.where(q == 65535, np.nan, e["o"] + e["s"] * q).reshape(-1, n)
    blocks = [a[b:b + k] for b in range(0, len(cycles), k)]
    np.testing.assert_allclose(busy, [x[:, :, 0].mean(0) for x in blocks], atol=e["s"])
    for j, name in enumerate(names[1:], 1):
        np.testing.assert_array_equal(dec(s["channel"][name]).reshape(-1, n), [x[:, :, j].sum(0) for x in blocks], name)
    # the ideal channel: none of it
    assert "channel" not in replay.replay_data(run_plots.open_log(logs["ideal"]))
