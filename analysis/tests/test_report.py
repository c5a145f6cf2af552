"""Tests of the analysis code on a small run log and a small sweep that they produce with
dmpcsim (the DMPCSIM environment variable, set by ctest; else build/app/dmpcsim). They
check that every figure exists and is not empty, and that what is plotted matches
independent SQL queries of the same files."""
import math
import os
import pathlib
import sqlite3
import subprocess
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(os.environ.get("DMPC_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(ROOT / "analysis"))

from dmpc_analysis import run_plots, stats, sweep_plots  # noqa: E402
from log_copies import copy_with  # noqa: E402

DMPCSIM = os.environ.get("DMPCSIM", str(ROOT / "build" / "app" / "dmpcsim"))


def dmpcsim(*args):
    r = subprocess.run([DMPCSIM, *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r


@pytest.fixture(scope="module")
def run_log(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    log = d / "run.sqlite"
    dmpcsim("run", ROOT / "scenarios" / "paper_loss10.textproto", "--set", "duration_s=6", "--quiet", "--db", log)
    return log


@pytest.fixture(scope="module")
def run_report(run_log, tmp_path_factory):
    out = tmp_path_factory.mktemp("run-report")
    dmpcsim("report", run_log, "-o", out)
    return out, run_plots.report(run_log, tmp_path_factory.mktemp("run-report-data"))


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    f = d / "s.textproto"
    f.write_text(
        f'name: "t"\nbase: "{ROOT / "scenarios" / "paper.textproto"}"\nset: "duration_s=3"\n'
        'set: "network.loss.model=\\"bernoulli\\""\n'
        'axes { field: "network.loss.p" values: ["0", "0.2", "0.4"] name: "loss" }\n'
        'axes { field: "admm.n_max" values: ["1", "4"] name: "n_max" }\nseeds: 3\n')
    dmpcsim("sweep", f, "-j", "2", "--out", d / "out", "--quiet")
    return d / "out"


def db(path):
    return sqlite3.connect(f"file:{path}?mode=ro", uri=True)


# ---- a run ---------------------------------------------------------------------------

def test_every_run_figure_exists_in_png_and_svg_and_index_shows_them(run_report):
    out, _ = run_report
    html = (out / "index.html").read_text()
    for name, _, _ in run_plots.FIGURES:
        for ext in ("png", "svg"):
            p = out / f"{name}.{ext}"
            assert p.exists() and p.stat().st_size > 5000, p
        assert f"{name}.png" in html
    assert (out / "trajectories.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "min distance [m]" in html and "fingerprint" in html


def test_min_distance_matches_sql(run_log, run_report):
    t, d = run_report[1]["min_distance"]
    c = db(run_log)
    n = c.execute("SELECT count(*) FROM robots").fetchone()[0]
    q = c.execute(
        "SELECT a.t_ns, min((a.x_m - b.x_m) * (a.x_m - b.x_m) + (a.y_m - b.y_m) * (a.y_m - b.y_m)) FROM states a "
        "JOIN states b ON a.t_ns = b.t_ns AND a.robot < b.robot "
        "WHERE a.t_ns IN (SELECT t_ns FROM states GROUP BY t_ns HAVING count(*) = ?) GROUP BY a.t_ns ORDER BY a.t_ns",
        (n,)).fetchall()
    assert len(q) == len(t) > 50
    np.testing.assert_allclose(t, [r[0] * 1e-9 for r in q], rtol=0, atol=1e-12)
    np.testing.assert_allclose(d, [math.sqrt(r[1]) for r in q], rtol=1e-12)
    # The summary's minimum is the minimum over the same samples.
    summary = run_plots.run_info(c)["summary"]
    assert summary["min_distance_m"] == pytest.approx(d.min(), rel=1e-12)


def test_max_phi_and_theta_match_sql(run_log, run_report):
    t, m = run_report[1]["max_phi"]
    c = db(run_log)
    q = dict(c.execute("SELECT t_ns, max(abs(phi)) FROM states GROUP BY t_ns").fetchall())
    np.testing.assert_allclose(m, [q[round(x * 1e9)] for x in t], rtol=1e-15)
    th = run_report[1]["theta"]
    for robot, (tt, a, b) in th.items():
        rows = c.execute("SELECT theta1_m_s, theta2_m_s FROM states WHERE robot = ? ORDER BY t_ns", (robot,)).fetchall()
        np.testing.assert_array_equal(a, [r[0] for r in rows])
        np.testing.assert_array_equal(b, [r[1] for r in rows])


def test_message_fates_match_sql(run_log, run_report):
    t, counts = run_report[1]["message_fates"]
    c = db(run_log)
    for fate, n in c.execute("SELECT fate, count(*) FROM messages WHERE dst IS NOT NULL GROUP BY fate"):
        assert counts[fate].sum() == n, fate
    assert "random_loss" in counts, "paper_loss10 loses messages"
    b3 = c.execute("SELECT count(*) FROM messages WHERE dst IS NOT NULL AND fate = 'delivered' AND t_ns >= 3e9 AND t_ns < 4e9")
    assert counts["delivered"][3] == b3.fetchone()[0]


def test_residuals_match_sql(run_log, run_report):
    t, p, d = run_report[1]["residuals"]
    c = db(run_log)
    cycles = c.execute("SELECT count(DISTINCT cycle) FROM admm").fetchone()[0]
    assert len(t) == cycles
    # Cycle 10: the largest final primal residual over robots.
    want = c.execute(
        "SELECT max(primal_residual_m_s) FROM admm a WHERE cycle = 10 AND iteration = "
        "(SELECT max(iteration) FROM admm b WHERE b.cycle = 10 AND b.robot = a.robot)").fetchone()[0]
    first = c.execute("SELECT min(cycle) FROM admm").fetchone()[0]
    assert p[10 - first] == want


def test_communication_graph_matches_sql_and_lambda2_is_connectivity(run_log, run_report):
    t, ne, l2, edges = run_report[1]["comm_graph"]
    c = db(run_log)
    q = dict(c.execute(
        "SELECT cycle, count(*) FROM (SELECT DISTINCT cycle, min(src, dst), max(src, dst) FROM messages "
        "WHERE dst IS NOT NULL AND fate = 'delivered' AND kind = 1 GROUP BY cycle, src, dst) GROUP BY cycle").fetchall())
    cycles = [r[0] for r in c.execute("SELECT DISTINCT cycle FROM messages WHERE dst IS NULL AND kind = 1 ORDER BY cycle")]
    assert list(ne) == [q.get(k, 0) for k in cycles]
    n = c.execute("SELECT count(*) FROM robots").fetchone()[0]
    for k in range(len(cycles)):
        # lambda_2 > 0 exactly when the graph is connected (a union-find check).
        parent = list(range(n))

        def find(i):
            while parent[i] != i:
                i = parent[i]
            return i

        for i, j in edges[k]:
            parent[find(i)] = find(j)
        connected = len({find(i) for i in range(n)}) == 1
        assert (l2[k] > 1e-9) == connected, k


def test_summary_lists_losses_by_cause_apart_from_out_of_range(run_log, run_report):
    html = (run_report[0] / "index.html").read_text()
    c = db(run_log)
    fates = dict(c.execute("SELECT fate, count(*) FROM messages WHERE dst IS NOT NULL GROUP BY fate").fetchall())
    lost = {f: n for f, n in fates.items() if f not in ("delivered", "out_of_range")}
    assert lost, "paper_loss10 loses messages"
    cell = html.split("<th>lost (by cause)</th><td>")[1].split("</td>")[0]
    total, causes = cell.split(" (")
    assert int(total) == sum(lost.values())
    assert sorted(causes.rstrip(")").split(", ")) == sorted(f"{f} {n}" for f, n in lost.items())
    assert f"<th>out of range (not counted as lost)</th><td>{fates['out_of_range']}</td>" in html
    # How cycles ended, counted from the log's cycle.end records.
    ends = dict(c.execute("SELECT detail, count(*) FROM records WHERE kind = 'cycle.end' GROUP BY detail").fetchall())
    windows = sum(n for r, n in ends.items() if r.startswith("window_exhausted"))
    assert f"<th>robot-cycles cut short by a solve overrun</th><td>{ends.get('solve_overrun', 0)}</td>" in html
    assert f"<th>robot-cycles cut short by an exhausted waiting window</th><td>{windows}</td>" in html


def test_log_axes_span_the_meaningful_range_and_mark_what_lies_below():
    # 200 values spread over [1e-3, 1], one exact 0 and one 1e-16: the 1st percentile of the
    # positive values is about 1.1e-3, so the axis runs from 1e-3 to 1, not from 1e-16.
    v = np.concatenate([[0.0, 1e-16], np.logspace(-3, 0, 200)])
    assert run_plots.log_limits(v) == (1e-3, 1.0)
    assert run_plots.log_limits([0.0, -1.0]) == (None, None)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots()
    below = run_plots.plot_log_clipped(ax, np.arange(len(v)), v, 1e-3)
    plt.close(fig)
    assert list(np.nonzero(below)[0]) == [0, 1], "the 0 and the 1e-16 are drawn on the axis and marked"


def test_report_refuses_a_file_that_is_not_a_log(tmp_path):
    bad = tmp_path / "x.sqlite"
    sqlite3.connect(bad).execute("CREATE TABLE t (x)")
    r = subprocess.run([DMPCSIM, "report", str(bad), "-o", str(tmp_path / "o")], capture_output=True, text=True)
    assert r.returncode != 0 and "neither a dmpcsim event log nor sweep results" in r.stderr


def test_the_analysis_refuses_a_log_of_another_schema_version_naming_it(run_log, tmp_path):
    old = copy_with(run_log, tmp_path / "old.sqlite", "UPDATE run SET schema_version = 3")
    with pytest.raises(ValueError, match=f"schema version 3, this analysis reads version {run_plots.SCHEMA_VERSION}"):
        run_plots.open_log(old)
    assert run_plots.open_log(run_log).execute("SELECT count(*) FROM states").fetchone()[0] > 0


# ---- a sweep -------------------------------------------------------------------------

def test_the_pooled_table_holds_the_combinations_aggregates_and_intervals_within_the_values(sweep_dir):
    c = db(sweep_dir / "results.sqlite")
    axes = [r[0] for r in c.execute("SELECT name FROM axes ORDER BY position")]
    full = ",".join(axes)
    rows = c.execute("SELECT combination, metric, n, mean, sd, ci95_low, ci95_high, ci_method FROM aggregates").fetchall()
    assert len(rows) > 100
    for comb, metric, n, mean, sd, lo, hi, method in rows:
        assert method == (None if n == 0 else "wilson" if metric in stats.BINARY else "bootstrap"), metric
        key = c.execute(f'SELECT {", ".join(chr(34) + a + chr(34) for a in axes)} FROM combinations WHERE combination = ?',
                        (comb,)).fetchone()
        where = " AND ".join(f'"{a}" = ?' for a in axes)
        got = c.execute(f"SELECT n, mean, sd, ci95_low, ci95_high FROM pooled WHERE grouping = ? AND metric = ? AND {where}",
                        (full, metric, *key)).fetchone()
        assert got == (n, mean, sd, lo, hi), (comb, metric)
    # Every pooled interval lies within the values it summarises.
    cols = {r[0]: r[1] for r in c.execute("SELECT name, column_name FROM metrics")}
    checked = 0
    for grouping, metric, lo, hi, *key in c.execute(
            f'SELECT grouping, metric, ci95_low, ci95_high, {", ".join(chr(34) + a + chr(34) for a in axes)} FROM pooled '
            "WHERE ci95_low IS NOT NULL AND ci_method = 'bootstrap'"):
        cond = [(a, v) for a, v in zip(axes, key) if v is not None]
        where = "".join(f' AND "{a}" = ?' for a, _ in cond)
        vmin, vmax = c.execute(f'SELECT min("{cols[metric]}"), max("{cols[metric]}") FROM runs WHERE status = \'ok\'{where}',
                               [v for _, v in cond]).fetchone()
        assert vmin <= lo <= hi <= vmax, (grouping, metric, key)
        checked += 1
    assert checked > 100


def test_sweep_figures_exist_and_plot_the_combinations_table(sweep_dir, tmp_path):
    out = tmp_path / "rep"
    dmpcsim("report", sweep_dir, "-o", out)
    html = (out / "index.html").read_text()
    data = sweep_plots.report(sweep_dir / "results.sqlite", tmp_path / "rep2")
    assert set(data) == {f"sweep_{m}_vs_{x}" for m in ("collided", "min_distance_m", "convergence_time_s")
                         for x in ("loss", "n_max")}
    for name in data:
        for ext in ("png", "svg"):
            assert (out / f"{name}.{ext}").stat().st_size > 5000
        assert f"{name}.png" in html
    c = db(sweep_dir / "results.sqlite")
    # Loss 0: the seed varies nothing (one distinct run of three); with loss it does.
    assert c.execute("SELECT max(distinct_runs) FROM combinations WHERE loss = 0").fetchone()[0] == 1
    assert c.execute("SELECT min(distinct_runs) FROM combinations WHERE loss > 0").fetchone()[0] == 3
    assert html.count("3 runs, 1 distinct: the seed varies nothing here") == 2
    assert html.count("3 runs, 3 distinct<") == 4
    assert "2 of 6 combinations have identical runs" in html
    for metric in ("collided", "min_distance_m", "convergence_time_s"):
        series = data[f"sweep_{metric}_vs_loss"]
        assert list(series) == [("1",), ("4",)], "one line per n_max"
        for (n_max,), (xlabels, pts) in series.items():
            assert xlabels == ["0", "0.2", "0.4"]
            for x, (n, mean, sd, lo, hi, runs, distinct) in zip(xlabels, pts):
                want = c.execute(
                    f'SELECT "{metric}_n", "{metric}_mean", "{metric}_ci95_low", "{metric}_ci95_high" FROM combinations '
                    "WHERE loss = ? AND n_max = ?", (float(x), int(n_max))).fetchone()
                assert n == want[0]
                for g, w in zip((mean, lo, hi), want[1:]):
                    assert (math.isnan(g) and w is None) or g == pytest.approx(w, rel=1e-12), (metric, n_max, x)
        # Against n_max: one line per loss rate, the same numbers.
        other = data[f"sweep_{metric}_vs_n_max"]
        assert list(other) == [("0",), ("0.2",), ("0.4",)]
        for (loss,), (xlabels, pts) in other.items():
            for n_max, p in zip(xlabels, pts):
                assert p[0] == dict(zip(series[(n_max,)][0], series[(n_max,)][1]))[loss][0]


def test_sweep_plots_facet_when_the_lines_would_be_too_many():
    ax = [("a", "x.a", [str(i) for i in range(3)], "", "s"), ("n_max", "admm.n_max", ["1", "2", "3"], "", ""),
          ("b", "x.b", ["u", "v", "w"], "g", ""), ("c", "x.c", ["p", "q", "r"], "g", "")]
    assert sweep_plots.axis_label(ax[0]) == "a (x.a) [s]"
    assert sweep_plots.axis_label(ax[1]) == "n_max (admm.n_max)"
    assert [d[0] for d in sweep_plots.dimensions(ax)] == ["a", "n_max", "b"], "c is zipped with b"
    # 3 x 3 lines would be too many: a panel per b (until 2026-12-24 b was pooled), a line per n_max
    assert sweep_plots.layout(ax, "a") == ("b", ["n_max"], [])
    assert sweep_plots.line_axes(ax, "a") == ["n_max"]
    assert sweep_plots.line_axes(ax[:2], "a") == ["n_max"]
    # (analysis/tests/test_sweep_facets.py tests the facets on sweeps)


# ---- figure styling ------------------------------------------------------------------

def _capture(monkeypatch, module):
    """Keeps every figure that `module` saves, by name, before it is closed."""
    figs = {}
    orig = module.save_figure

    def keep(fig, outdir, name):
        figs[name] = fig
        return orig(fig, outdir, name)

    monkeypatch.setattr(module, "save_figure", keep)
    return figs


def test_run_figures_draw_the_curve_over_the_paths_and_out_of_range_apart(run_log, tmp_path, monkeypatch):
    figs = _capture(monkeypatch, run_plots)
    run_plots.report(run_log, tmp_path)
    ax = figs["trajectories"].axes[0]
    paths = [l for l in ax.get_lines() if l.get_label().startswith("robot ")]
    assert len(paths) == 8
    styles = {(l.get_linestyle(), l.get_marker()) for l in paths}
    assert len(styles) == len(paths), "every robot's path has its own line style and marker"
    # The only collections are the contour's lines (its class depends on matplotlib's version).
    assert len(ax.collections) >= 1
    curve_z = min(c.get_zorder() for c in ax.collections)
    assert curve_z > max(l.get_zorder() for l in paths), "the curve is drawn over the paths"
    upper, lower = figs["message_fates"].axes[:2]
    assert "out_of_range" not in upper.get_legend_handles_labels()[1]
    assert any("out_of_range" in lab for lab in lower.get_legend_handles_labels()[1])
    # Log axes: from the decade below the 1st percentile of the plotted residuals.
    t, p, d = run_plots.residuals_data(db(run_log))
    lo, hi = figs["residuals"].axes[0].get_ylim()
    assert (lo, hi) == run_plots.log_limits(p, d)
    assert lo > 1e-15, "not stretched down to 1e-16"


def test_sweep_lines_that_coincide_stay_distinguishable(sweep_dir, tmp_path, monkeypatch):
    figs = _capture(monkeypatch, sweep_plots)
    sweep_plots.report(sweep_dir / "results.sqlite", tmp_path)
    ax = figs["sweep_collided_vs_loss"].axes[0]
    lines = [l for l in ax.get_lines() if l.get_label().startswith("n_max")]
    assert [l.get_label() for l in lines] == ["n_max = 1", "n_max = 4"]
    assert len({(l.get_linestyle(), l.get_marker()) for l in lines}) == 2
    assert lines[0].get_markersize() > lines[1].get_markersize(), "the line drawn first has the larger markers"
    x0, x1 = (l.get_xdata() for l in lines)
    assert all(a < b for a, b in zip(x0, x1)), "dodged sideways"


def test_a_sweep_figure_without_values_says_so_in_the_figure_and_its_caption(sweep_dir, tmp_path, monkeypatch):
    # 3 s runs of the paper: none converges (its robots converge at about 30 s), so the
    # convergence-time figure has no point; it says why instead of showing empty axes.
    c = db(sweep_dir / "results.sqlite")
    assert c.execute("SELECT count(convergence_time_s) FROM runs").fetchone()[0] == 0, "the fixture's runs converge now"
    assert c.execute("SELECT count(min_distance_m) FROM runs").fetchone()[0] > 0
    figs = _capture(monkeypatch, sweep_plots)
    sweep_plots.report(sweep_dir / "results.sqlite", tmp_path)
    texts = [t.get_text() for t in figs["sweep_convergence_time_s_vs_loss"].axes[0].texts]
    assert texts == ["no run converged: no convergence time to show"]
    assert len(figs["sweep_min_distance_m_vs_loss"].axes[0].texts) == 0
    index = (tmp_path / "index.html").read_text()
    assert "convergence time against loss, one line per n_max (empty: no run converged" in index
    assert "minimum distance against loss, one line per n_max (empty" not in index
