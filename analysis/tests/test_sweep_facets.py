"""Faceted sweep figures and the channel figures of the sweep report (docs/SWEEPS.md,
"Reports"). A figure whose other axes have more than MAX_LINES value combinations gets one
panel per value of a facet dimension and one line per combination of the rest; a sweep on
a shared radio channel gets figures of the busy fraction, the collision loss and the stale
share. Small sweeps made with the built dmpcsim (DMPCSIM, set by ctest; else
build/app/dmpcsim), 8 robots for 1 s each:

- `chan`: channel (ideal, DCF 6 and 12 Mb/s, TDMA 6 Mb/s) x waiting window (a zip group of
  two axes, 3 values) x n_max (1, 2, 3) x 2 seeds, on scenarios/paper_wifi.textproto:
  every figure is faceted (against n_max, channel and window the other dimensions have
  4 x 3, 3 x 3 and 4 x 3 value combinations);
- `wide`: the paper on the ideal channel, loss model x loss rate (zipped) x n_max (5
  values) x eta3 (2): against the loss model the rest has 2 x 5 x 2 = 20 combinations, the
  facet would leave 10 lines, and the grouping by model, rate and n_max is not in the pooled
  table: the figure pools as before;
- `ideal`: the paper on the ideal channel, loss x n_max: no facet, no channel figure.

Expectations are independent SQL queries of results.sqlite."""
import math
import os
import pathlib
import sqlite3
import subprocess
import sys
from collections import OrderedDict

import pytest

ROOT = pathlib.Path(os.environ.get("DMPC_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(ROOT / "analysis"))

from dmpc_analysis import sweep_plots  # noqa: E402

DMPCSIM = os.environ.get("DMPCSIM", str(ROOT / "build" / "app" / "dmpcsim"))
BASE = ["collided", "min_distance_m", "convergence_time_s"]
CHANNEL = ["channel_busy_fraction_mean", "channel_collision_loss", "stale_share"]
PHY = 'standard: \\"80211p\\" tx_power_dbm: 20 path_loss { model: \\"log_distance\\" exponent: 3 ' \
      'reference_distance_m: 1 reference_loss_db: 47.8 }'
CHANNELS = ["{}",
            f'{{mac: \\"dcf\\" rate_mbps: 6 {PHY} send_jitter_s: 0.002}}',
            f'{{mac: \\"dcf\\" rate_mbps: 12 {PHY} send_jitter_s: 0.002}}',
            f'{{mac: \\"tdma\\" rate_mbps: 6 {PHY} tdma {{ slot_bytes: 200 }}}}']
CHANNEL_LABELS = ["ideal", "dcf 6 Mb/s", "dcf 12 Mb/s", "tdma 6 Mb/s"]
WINDOWS = ["0.004", "0.006", "0.008"]


def make_sweep(d, text):
    f = d / "s.textproto"
    f.write_text(text)
    r = subprocess.run([DMPCSIM, "sweep", str(f), "-j", "1", "--out", str(d / "out"), "--quiet"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return d / "out"


def report(sweep, outdir):
    """sweep_plots.report with every figure kept (by name) before it is closed."""
    figs = {}
    orig = sweep_plots.save_figure

    def keep(fig, out, name):
        figs[name] = fig
        return orig(fig, out, name)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(sweep_plots, "save_figure", keep)
        data = sweep_plots.report(sweep / "results.sqlite", outdir)
    return data, figs, (outdir / "index.html").read_text()


@pytest.fixture(scope="module")
def chan(tmp_path_factory):
    d = tmp_path_factory.mktemp("chan")
    quoted = ", ".join(f'"{c}"' for c in CHANNELS)
    labels = ", ".join(f'"{c}"' for c in CHANNEL_LABELS)
    windows = ", ".join(f'"{w}"' for w in WINDOWS)
    out = make_sweep(d, f'name: "chan"\nbase: "{ROOT / "scenarios" / "paper_wifi.textproto"}"\nset: "duration_s=1"\n'
                        f'axes {{ field: "network.channel" name: "channel" values: [{quoted}] labels: [{labels}] }}\n'
                        f'axes {{ field: "timing.beacon_window_s" name: "window" zip: "w" unit: "s" values: [{windows}] }}\n'
                        f'axes {{ field: "timing.update_window_s" name: "update_window" zip: "w" unit: "s" '
                        f'values: [{windows}] }}\n'
                        'axes { field: "admm.n_max" name: "n_max" values: ["1", "2", "3"] }\nseeds: 2\n')
    return out, report(out, tmp_path_factory.mktemp("chan-report"))


@pytest.fixture(scope="module")
def wide(tmp_path_factory):
    d = tmp_path_factory.mktemp("wide")
    out = make_sweep(d, f'name: "wide"\nbase: "{ROOT / "scenarios" / "paper.textproto"}"\nset: "duration_s=1"\n'
                        'set: "network.loss.mean_burst=5"\n'
                        'axes { field: "network.loss.model" values: ["\\"bernoulli\\"", "\\"gilbert_elliott\\""] '
                        'name: "model" }\n'
                        'axes { field: "network.loss.p" values: ["0.1", "0.3"] name: "loss" zip: "rate" }\n'
                        'axes { field: "network.loss.mean_loss" values: ["0.1", "0.3"] name: "ge_loss" zip: "rate" }\n'
                        'axes { field: "admm.n_max" values: ["1", "2", "3", "4", "5"] name: "n_max" }\n'
                        'axes { field: "controller.eta3" values: ["5", "6"] name: "eta3" }\nseeds: 1\n')
    return out, report(out, tmp_path_factory.mktemp("wide-report"))


@pytest.fixture(scope="module")
def ideal(tmp_path_factory):
    d = tmp_path_factory.mktemp("ideal")
    out = make_sweep(d, f'name: "ideal"\nbase: "{ROOT / "scenarios" / "paper.textproto"}"\nset: "duration_s=1"\n'
                        'set: "network.loss.model=\\"bernoulli\\""\n'
                        'axes { field: "network.loss.p" values: ["0", "0.3"] name: "loss" }\n'
                        'axes { field: "admm.n_max" values: ["1", "3"] name: "n_max" }\nseeds: 2\n')
    return out, report(out, tmp_path_factory.mktemp("ideal-report"))


def sql(sweep, q, *a):
    c = sqlite3.connect(f"file:{sweep / 'results.sqlite'}?mode=ro", uri=True)
    try:
        return c.execute(q, a).fetchall()
    finally:
        c.close()


def same(got, want):
    return (want is None and math.isnan(got)) or (want is not None and got == pytest.approx(want, rel=1e-12))


def panels(fig):
    """The axes of a figure that show data (a free cell of the grid, holding the legend, is off)."""
    return [a for a in fig.axes if a.axison]


def suptext(fig, which):
    """The figure's suptitle or supylabel text (matplotlib 3.6 has no getter)."""
    t = getattr(fig, f"_{which}")
    return t.get_text() if t is not None else ""


def drawn_lines(ax):
    return [line for line in ax.get_lines() if not line.get_label().startswith("_")]


# ---- which dimension is the facet --------------------------------------------------------

def test_the_facet_is_the_dimension_with_the_fewest_values_but_n_max():
    # scenarios/sweep_channel.textproto's axes: channel (5), team zipped with the curve (3), n_max (6)
    ax = [("channel", "network.channel", ["ideal", "dcf 6 Mb/s", "dcf 12 Mb/s", "tdma 6 Mb/s", "tdma 12 Mb/s"], "", ""),
          ("team", "robots", ["8", "32", "100"], "team", "robots"),
          ("curve_radius_m", "curve", ["1.146", "4.584", "14.324"], "team", "m"),
          ("n_max", "admm.n_max", ["1", "2", "3", "5", "8", "10"], "", "")]
    assert sweep_plots.layout(ax, "n_max") == ("team", ["channel"], [])
    assert sweep_plots.layout(ax, "channel") == ("team", ["n_max"], [])
    assert sweep_plots.layout(ax, "team") == ("channel", ["n_max"], []), "n_max is never the facet"
    # Two axes and n_max: at most 8 lines, no facet, as before.
    assert sweep_plots.layout(ax[:1] + ax[3:], "n_max") == (None, ["channel"], [])
    # 3 x 3 other combinations: b (zipped with c) is the facet, n_max the lines.
    ax = [("a", "x.a", ["0", "1", "2"], "", "s"), ("n_max", "admm.n_max", ["1", "2", "3"], "", ""),
          ("b", "x.b", ["u", "v", "w"], "g", ""), ("c", "x.c", ["p", "q", "r"], "g", "")]
    assert sweep_plots.layout(ax, "a") == ("b", ["n_max"], [])
    assert sweep_plots.layout(ax, "b") == ("a", ["n_max"], []), "of equally many values, the first axis"


def test_without_a_facet_that_fits_the_figure_pools_as_before():
    n_max = ("n_max", "admm.n_max", ["1", "2", "3", "4", "5"], "", "")
    a, b, c = (("a", "x.a", ["0", "1"], "", ""), ("b", "x.b", ["0", "1"], "", ""), ("c", "x.c", ["0", "1"], "", ""))
    # Against a: b x n_max x c = 20; facet b leaves 10 lines: n_max only, c pooled (a grouping by
    # a, b and n_max, which the pooled table of these four dimensions does not hold).
    assert sweep_plots.layout([a, b, n_max, c], "a") == ("b", ["n_max"], ["c"])
    pooled_table = {"", "a", "b", "n_max", "c", "a,b", "a,n_max", "a,c", "b,n_max", "b,c", "n_max,c", "a,b,n_max,c"}
    assert sweep_plots.layout([a, b, n_max, c], "a", pooled_table) == (None, ["n_max"], ["b", "c"])
    assert sweep_plots.line_axes([a, b, n_max, c], "a", pooled_table) == ["n_max"]
    # A facet of more than MAX_PANELS values is not drawn.
    many = ("m", "x.m", [str(i) for i in range(sweep_plots.MAX_PANELS + 1)], "", "")
    assert sweep_plots.layout([a, many, n_max], "a") == (None, ["n_max"], ["m"])
    # Only n_max beside x: its lines, however many.
    ten = ("n_max", "admm.n_max", [str(i) for i in range(1, 11)], "", "")
    assert sweep_plots.layout([a, ten], "a") == (None, ["n_max"], [])
    # The rest beyond MAX_LINES and no n_max among it: one line a panel, the rest pooled.
    nine = ("d", "x.d", [str(i) for i in range(9)], "", "")
    assert sweep_plots.layout([a, b, nine], "a") == ("b", [], ["d"])


# ---- the faceted figures of a channel sweep ----------------------------------------------

def test_faceted_figures_have_a_panel_per_facet_value_and_a_line_per_value_of_the_rest(chan):
    sweep, (data, figs, index) = chan
    want = {"n_max": ("window", WINDOWS, "channel", CHANNEL_LABELS),
            "channel": ("window", WINDOWS, "n_max", ["1", "2", "3"]),
            "window": ("channel", CHANNEL_LABELS, "n_max", ["1", "2", "3"])}
    assert set(data) == {f"sweep_{m}_vs_{x}" for m in BASE + CHANNEL for x in want}
    for x, (facet, values, line, line_values) in want.items():
        for metric in BASE + CHANNEL:
            name = f"sweep_{metric}_vs_{x}"
            d = data[name]
            assert isinstance(d, sweep_plots.Panels) and d.facet == facet, name
            assert list(d) == values, name
            for series in d.values():
                assert list(series) == [(v,) for v in line_values], name
            shown = panels(figs[name])
            assert len(shown) == len(values), f"{name}: one axes object per {facet} value"
            for ax in shown:
                assert [line.get_label() for line in drawn_lines(ax)] == [f"{line} = {v}" for v in line_values], name
            assert suptext(figs[name], "supylabel") and not any(ax.get_ylabel() for ax in shown), \
                "one y label for the panels"
            assert suptext(figs[name], "suptitle").endswith(f"one panel per {facet}")
            caption = f"against {x}, one panel per {facet}, one line per {line}"
            assert f"{caption};" in index or f"{caption} (" in index, caption
    # The panels' titles name the facet value with its unit, and the axis zipped with it.
    titles = [ax.get_title() for ax in panels(figs["sweep_min_distance_m_vs_n_max"])]
    assert titles == [f"window = {w} s (update_window = {w} s)" for w in WINDOWS]
    assert [ax.get_title() for ax in panels(figs["sweep_collided_vs_window"])] == [f"channel = {c}" for c in CHANNEL_LABELS]
    # 4 panels, 3 to a row: the free cell holds the legend.
    fig = figs["sweep_collided_vs_window"]
    assert len(fig.axes) == 6 and [a.axison for a in fig.axes] == [True] * 4 + [False] * 2
    assert fig.axes[4].get_legend() is not None


def test_faceted_figures_plot_the_combinations_table(chan):
    sweep, (data, figs, _) = chan
    for metric in ("collided", "min_distance_m", "channel_busy_fraction_mean", "channel_collision_loss"):
        d = data[f"sweep_{metric}_vs_n_max"]
        shown = panels(figs[f"sweep_{metric}_vs_n_max"])
        for ax, (window, series) in zip(shown, d.items()):
            for line, ((channel,), (xlabels, pts)) in zip(drawn_lines(ax), series.items()):
                assert xlabels == ["1", "2", "3"]
                for n_max, (n, mean, sd, lo, hi, runs, distinct) in zip(xlabels, pts):
                    want = sql(sweep, f'SELECT "{metric}_n", "{metric}_mean", "{metric}_ci95_low", '
                                      f'"{metric}_ci95_high", runs, distinct_runs FROM combinations '
                                      "WHERE channel = ? AND window = ? AND n_max = ?",
                               channel, float(window), int(n_max))
                    assert len(want) == 1
                    wn, wmean, wlo, whi, wruns, wdistinct = want[0]
                    assert (n, runs, distinct) == (wn, wruns, wdistinct) == (2, 2, wdistinct)
                    assert same(mean, wmean) and same(lo, wlo) and same(hi, whi), (metric, window, channel, n_max)
                assert list(line.get_ydata()) == pytest.approx([p[1] for p in pts], rel=1e-12, nan_ok=True)
    # The faceted figures against channel: the same numbers by window and n_max.
    d = data["sweep_min_distance_m_vs_channel"]
    for window, series in d.items():
        for (n_max,), (xlabels, pts) in series.items():
            for channel, p in zip(xlabels, pts):
                other = data["sweep_min_distance_m_vs_n_max"][window][(channel,)]
                assert p == other[1][other[0].index(n_max)]


def test_the_channel_figures_show_busy_fraction_collision_loss_and_stale_share(chan):
    sweep, (data, figs, index) = chan
    # Runs on the shared channel have a busy medium and collisions; the ideal channel's are 0.
    busy = data["sweep_channel_busy_fraction_mean_vs_n_max"]
    loss = data["sweep_channel_collision_loss_vs_n_max"]
    for window in WINDOWS:
        assert all(p[1] == 0 for p in busy[window][("ideal",)][1])
        assert all(p[1] > 0 for c in CHANNEL_LABELS[1:] for p in busy[window][(c,)][1])
        assert any(p[1] > 0 for p in loss[window][("dcf 6 Mb/s",)][1])
    # The stale share: each run's stale / delivered messages, averaged over the runs; the band
    # is their range (no sweep metric, no interval).
    stale = data["sweep_stale_share_vs_n_max"]
    nonzero = 0
    for window, series in stale.items():
        for (channel,), (xlabels, pts) in series.items():
            for n_max, (n, mean, sd, lo, hi, runs, distinct) in zip(xlabels, pts):
                shares = [s / d for s, d in sql(
                    sweep, "SELECT messages_stale, messages_delivered FROM runs WHERE status = 'ok' "
                           "AND channel = ? AND window = ? AND n_max = ?", channel, float(window), int(n_max))]
                assert n == runs == len(shares) == 2
                assert mean == pytest.approx(sum(shares) / len(shares), rel=1e-12)
                assert (lo, hi) == (min(shares), max(shares))
                nonzero += mean > 0
    assert nonzero > 0, "the check needs runs with stale messages"
    # The captions and the title say what each figure is.
    assert "one panel per window, one line per channel; the stale share is each run's messages_stale / " \
           "messages_delivered" in index.replace("&#x27;", "'")
    assert "the band is the range of the runs (min to max), not a confidence interval" in index
    assert "the busy fraction is the share of the run a robot sensed the medium busy" in index
    assert "the share lost to collision + preamble_missed" in index
    assert "(mean of the runs, their range as band)" in suptext(figs["sweep_stale_share_vs_n_max"], "suptitle")
    assert "(mean, 95% CI band)" in suptext(figs["sweep_min_distance_m_vs_n_max"], "suptitle")
    # The combinations table has the channel metrics' columns (not the stale share: no sweep metric).
    assert "<th>channel busy fraction mean [95% CI]</th><th>collision loss mean [95% CI]</th>" in index
    assert "stale share mean" not in index


# ---- sweeps that keep their figures as they were -------------------------------------------

def test_a_sweep_whose_facet_grouping_is_not_pooled_keeps_its_pooled_figures(wide):
    sweep, (data, figs, index) = wide
    assert set(data) == {f"sweep_{m}_vs_{x}" for m in BASE for x in ("model", "loss", "n_max", "eta3")}
    for metric in ("collided", "min_distance_m"):
        d = data[f"sweep_{metric}_vs_model"]
        assert type(d) is OrderedDict and list(d) == [(str(n),) for n in range(1, 6)]
        assert len(figs[f"sweep_{metric}_vs_model"].axes) == 1
        for (n_max,), (xlabels, pts) in d.items():
            assert xlabels == ["bernoulli", "gilbert_elliott"]
            for model, (n, mean, sd, lo, hi, runs, distinct) in zip(xlabels, pts):
                (wn, wmean, wlo, whi, wruns), = sql(
                    sweep, "SELECT p.n, p.mean, p.ci95_low, p.ci95_high, p.runs FROM pooled p JOIN metrics m "
                           "ON m.name = p.metric WHERE m.column_name = ? AND p.grouping = 'model,n_max' "
                           "AND p.model = ? AND p.n_max = ?", metric, model, int(n_max))
                assert (n, runs) == (wn, wruns) == (4, 4)
                assert same(mean, wmean) and same(lo, wlo) and same(hi, whi)
    assert "<figcaption>minimum distance against model, one line per n_max, pooled over loss, eta3 (" in index
    # Against n_max the rest has 2 x 2 x 2 = 8 combinations: a line each, no facet.
    d = data["sweep_min_distance_m_vs_n_max"]
    assert type(d) is OrderedDict and len(d) == 8 and len(figs["sweep_min_distance_m_vs_n_max"].axes) == 1


def test_a_sweep_on_the_ideal_channel_gets_no_channel_figures(ideal):
    sweep, (data, figs, index) = ideal
    # Its results hold the channel metrics, all 0: the summary has no channel figures to give.
    cols = {r[0] for r in sql(sweep, "SELECT column_name FROM metrics")}
    assert {"channel_busy_fraction_mean", "channel_collision_loss", "messages_stale"} <= cols
    assert sql(sweep, "SELECT max(channel_busy_fraction_mean), max(channel_frames) FROM runs") == [(0, 0)]
    assert sql(sweep, "SELECT count(*) FROM runs WHERE messages_delivered > 0") == [(8,)]
    assert set(data) == {f"sweep_{m}_vs_{x}" for m in BASE for x in ("loss", "n_max")}
    assert not any("channel" in n or "stale" in n for n in figs)
    assert "busy fraction" not in index and "collision loss" not in index and "stale share" not in index
    assert all(type(d) is OrderedDict and len(figs[n].axes) == 1 for n, d in data.items())
