"""The report at each log level (dmpcsim run --db-level; docs/EVENTLOG.md, "Log levels"):
what a level keeps is drawn, from the same numbers as the full log gives; what it cannot
serve is left out with a note naming the level needed, or refused."""
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(os.environ.get("DMPC_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(ROOT / "analysis"))

from dmpc_analysis import replay, run_plots  # noqa: E402

DMPCSIM = os.environ.get("DMPCSIM", str(ROOT / "build" / "app" / "dmpcsim"))


def dmpcsim(*args):
    return subprocess.run([DMPCSIM, *map(str, args)], capture_output=True, text=True)


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("levels")
    out = {}
    for level in ("full", "states", "summary"):
        out[level] = d / f"{level}.sqlite"
        r = dmpcsim("run", ROOT / "scenarios" / "paper_loss10.textproto", "--set", "duration_s=4", "--quiet",
                    "--db", out[level], "--db-level", level)
        assert r.returncode == 0, r.stderr
    return out


@pytest.fixture(scope="module")
def reports(logs, tmp_path_factory):
    out = {}
    for level, log in logs.items():
        d = tmp_path_factory.mktemp(f"report-{level}")
        r = dmpcsim("report", log, "-o", d)
        assert r.returncode == 0, r.stderr
        out[level] = (d, r.stdout, run_plots.report(log, tmp_path_factory.mktemp(f"data-{level}")))
    return out


def test_states_draws_every_figure_from_the_same_numbers_as_full(reports):
    full, states = reports["full"][2], reports["states"][2]
    for name, _, _ in run_plots.FIGURES:
        assert (reports["states"][0] / f"{name}.png").stat().st_size > 5000, name
    t, ne, l2, edges = states["comm_graph"]
    np.testing.assert_array_equal(t, full["comm_graph"][0])
    np.testing.assert_array_equal(ne, full["comm_graph"][1])
    np.testing.assert_array_equal(l2, full["comm_graph"][2])
    assert edges == full["comm_graph"][3]
    tf, cf = full["message_fates"]
    ts, cs = states["message_fates"]
    assert set(cs) == set(cf) and "random_loss" in cs
    for fate in cf:  # no latency in this scenario: every decision falls in its cycle's second
        np.testing.assert_array_equal(cs[fate], cf[fate])
    for name in ("trajectories", "residuals", "min_distance"):
        assert repr(states[name]) == repr(full[name]), name
    assert states["notes"] == []


def test_states_replay_page_aggregates_from_the_counts_as_the_full_log_does(logs):
    full = run_plots.open_log(logs["full"])
    states = run_plots.open_log(logs["states"])
    a = replay.replay_data(full, "aggregated")
    b = replay.replay_data(states, "auto")
    assert b["meta"]["mode"] == "aggregated"
    assert a["agg"] == b["agg"]
    with pytest.raises(run_plots.LevelError, match="level 'full'"):
        replay.replay_data(states, "detail")


def test_summary_report_shows_the_summary_and_per_robot_results_and_names_the_level_each_figure_needs(reports):
    d, stdout, data = reports["summary"]
    html = (d / "index.html").read_text()
    assert "convergence time [s]" in html and "Per robot" in html and "log level" in html
    assert not list(d.glob("*.png")) and not (d / "replay.html").exists()
    assert {n for n, _ in data["notes"]} == {n for n, _, _ in run_plots.FIGURES} | {"replay.html"}
    for _, note in data["notes"]:
        assert "needs a log of level 'states' or 'full'" in note and "level 'summary'" in note
    assert "wrote 0 figures" in stdout


def test_analysis_views_that_need_messages_refuse_a_summary_log(logs):
    db = run_plots.open_log(logs["summary"])
    for fn in (run_plots.fates_data, run_plots.graph_data):
        with pytest.raises(run_plots.LevelError, match="this log is of level 'summary'"):
            fn(db)


def test_report_replay_detail_of_a_states_log_is_refused_with_the_level_named(logs, tmp_path):
    r = subprocess.run([sys.executable, ROOT / "analysis" / "report.py", logs["states"], "-o", tmp_path,
                        "--replay-mode", "detail"], capture_output=True, text=True)
    assert r.returncode == 2
    assert "needs a log of level 'full'" in r.stderr and "level 'states'" in r.stderr
