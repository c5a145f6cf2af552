"""The pandas loaders (issue #28): load_run and load_sweep on logfile.py's validated open,
checked against SQL counts of the same files. Logs made with the built dmpcsim (DMPCSIM,
set by ctest; else build/app/dmpcsim)."""
import json
import os
import pathlib
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

ROOT = pathlib.Path(os.environ.get("DMPC_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(ROOT / "analysis"))

from dmpc_analysis import load_run, load_sweep, loaders, logfile, run_plots  # noqa: E402
from log_copies import damaged_copy  # noqa: E402

DMPCSIM = os.environ.get("DMPCSIM", str(ROOT / "build" / "app" / "dmpcsim"))


def dmpcsim(*args):
    r = subprocess.run([DMPCSIM, *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    p = tmp_path_factory.mktemp("load") / "run.sqlite"
    dmpcsim("run", ROOT / "scenarios" / "paper_loss10.textproto", "--set", "duration_s=3", "--quiet", "--db", p)
    return p


def sql(log, q, *a):
    return sqlite3.connect(log).execute(q, a).fetchall()


def test_load_run_frames_match_sql_counts(log):
    run = load_run(log)
    (n_states,), = sql(log, "SELECT count(*) FROM states")
    assert list(run.states.columns) == ["t_s", "robot", "x_m", "y_m", "theta1_m_s", "theta2_m_s", "phi"]
    assert len(run.states) == n_states
    assert run.states["t_s"].tolist() == [r[0] / 1e9 for r in sql(log, "SELECT t_ns FROM states ORDER BY event_seq")]
    decisions = sql(log, "SELECT json_extract(j.value, '$[1]') FROM broadcasts b, json_each(b.decisions) j") + \
        sql(log, "SELECT fate FROM arrivals")
    names = dict(sql(log, "SELECT fate, name FROM fates"))
    expected = {}
    for (code,) in decisions:
        expected[names[code]] = expected.get(names[code], 0) + 1
    assert len(run.fates) == len(decisions) > 1000
    got = run.fates["fate"].value_counts()
    assert {k: int(v) for k, v in got.items() if v} == expected
    assert list(run.fates["fate"].cat.categories) == [r[0] for r in sql(log, "SELECT name FROM fates ORDER BY fate")]
    assert list(run.fates["kind"].cat.categories) == [r[0] for r in sql(log, "SELECT name FROM message_kinds ORDER BY kind")]
    (n_bc,), = sql(log, "SELECT count(*) FROM broadcasts")
    assert (run.messages["fate"] == "sent").sum() == n_bc and len(run.messages) == n_bc + len(decisions)
    assert {"t_s", "t_sent_s", "t_recv_s", "delay_s", "size_bytes"} <= set(run.messages.columns)
    (n_admm,), = sql(log, "SELECT count(*) FROM admm")
    assert len(run.admm) == n_admm and "primal_residual_m_s" in run.admm.columns
    assert run.admm["status"].dtype.name == "category"
    (n_cycles,), = sql(log, "SELECT count(*) FROM records WHERE kind = 'cycle.begin'")
    assert len(run.robot_cycles) == n_cycles
    (summary, text), = sql(log, "SELECT summary_json, scenario_text FROM run")
    assert run.scenario == text and run.summary["robots"] == json.loads(summary)["robots"] == run.robot_count
    assert run.summary["messages"]["sent"] == int(json.loads(summary)["messages"]["sent"]) == n_bc


def test_frames_are_read_once_on_first_use(log):
    run = load_run(log)
    assert "states" not in run.__dict__
    a = run.states
    assert run.states is a


def test_load_run_refuses_a_damaged_log_as_the_report_does(log, tmp_path):
    bad = damaged_copy(log, tmp_path / "bad.sqlite", ["UPDATE states SET robot = 77 WHERE event_seq = "
                                                     "(SELECT min(event_seq) FROM states)"])
    with pytest.raises(logfile.LogError, match="table states, column robot"):
        load_run(bad)


def test_plots_draw_into_the_callers_axes(log):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    run = load_run(log)
    fig, axs = plt.subplots(2, 2)
    assert loaders.plot_theta(run, ax=axs[0, 0]) is axs[0, 0]
    assert len(axs[0, 0].get_lines()) == 2 * run.robot_count and axs[0, 0].get_ylabel() == "θ [m/s]"
    loaders.plot_min_distance(run, ax=axs[0, 1])
    t, d = loaders.min_distance(run)
    t2, d2 = run_plots.min_distance_data(run_plots.open_log(log))
    np.testing.assert_allclose(t, t2, atol=1e-12)
    np.testing.assert_allclose(d, d2, rtol=1e-12)
    loaders.plot_residuals(run, ax=axs[1, 0])
    assert len(axs[1, 0].get_lines()) == 2
    loaders.plot_fates(run, ax=axs[1, 1])
    stacked = axs[1, 1].collections
    assert len(stacked) == sum(1 for f in run.fates["fate"].unique() if f != "out_of_range")
    plt.close(fig)


def test_load_sweep_matches_sql(tmp_path):
    f = tmp_path / "s.textproto"
    f.write_text(f'name: "l"\nbase: "{ROOT / "scenarios" / "paper.textproto"}"\nset: "duration_s=1"\n'
                 'axes { field: "admm.n_max" values: ["1", "2"] name: "n_max" }\nseeds: 2\n')
    dmpcsim("sweep", f, "-j", "1", "--out", tmp_path / "out", "--quiet")
    s = load_sweep(tmp_path / "out")
    c = sqlite3.connect(tmp_path / "out" / "results.sqlite")
    assert len(s.runs) == c.execute("SELECT count(*) FROM runs").fetchone()[0] == 4
    assert len(s.combinations) == 2 and len(s.pooled) == c.execute("SELECT count(*) FROM pooled").fetchone()[0]
    assert [a[0] for a in s.axes] == ["n_max"] and s.name == "l"


def test_the_paper_runs_full_log_loads_in_under_a_second(tmp_path):
    p = tmp_path / "paper.sqlite"
    dmpcsim("run", ROOT / "scenarios" / "paper.textproto", "--quiet", "--db", p)  # 60 s, 8 robots
    t0 = time.process_time()  # CPU time: the machine may be shared
    run = load_run(p)
    assert time.process_time() - t0 < 1.0
    assert run.robot_count == 8 and run.summary["sim_time_s"] == 60
