"""Issue #29, the analysis side: units, fates from the log's own tables, staleness beside
the losses, fault times on the figures, the module structure. One small run with a node
crash (paper_crash, crash at 15 s) made with the built dmpcsim (DMPCSIM, set by ctest;
else build/app/dmpcsim), reported with this tree's report.py."""
import ast
import os
import pathlib
import sqlite3
import subprocess
import sys

import pytest

ROOT = pathlib.Path(os.environ.get("DMPC_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(ROOT / "analysis"))

from dmpc_analysis import run_plots  # noqa: E402

DMPCSIM = os.environ.get("DMPCSIM", str(ROOT / "build" / "app" / "dmpcsim"))
PACKAGE = ROOT / "analysis" / "dmpc_analysis"


@pytest.fixture(scope="module")
def crash(tmp_path_factory):
    d = tmp_path_factory.mktemp("i29")
    log = d / "crash.sqlite"
    r = subprocess.run([DMPCSIM, "run", str(ROOT / "scenarios" / "paper_crash.textproto"), "--set", "duration_s=16",
                        "--set", "network.loss.model=bernoulli", "--set", "network.loss.p=0.1",
                        "--quiet", "--db", str(log)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = d / "report"
    data = run_plots.report(log, out)
    return log, out, data


# ---- B5: theta is in m/s --------------------------------------------------------------

def test_theta_and_the_residuals_are_labelled_in_m_per_s(crash):
    _, out, _ = crash
    theta = (out / "theta.svg").read_text()
    assert "θ [m/s]" in theta and "dimensionless" not in theta
    assert "[m/s]" in (out / "residuals.svg").read_text()
    for f in [p for p in PACKAGE.rglob("*.*") if p.suffix in (".py", ".js", ".html")]:  # no label calls theta dimensionless
        text = f.read_text(encoding="utf-8")
        assert "θ (dimensionless)" not in text and "\\u03b8 (dimensionless)" not in text, f
    js = "".join(p.read_text(encoding="utf-8") for p in sorted(PACKAGE.rglob("*.js")))
    assert "fmt(p.theta1, 3) + ' m/s" in js and "\\u03b8(t) [m/s]" in js


# ---- B3: no import cycle in the package -----------------------------------------------

def package_imports():
    """{module: set of package modules it imports}, at any depth of its code (an import
    inside a function is an import too)."""
    mods = {p.stem for p in PACKAGE.glob("*.py")}
    out = {}
    for m in mods:
        deps = set()
        for node in ast.walk(ast.parse((PACKAGE / f"{m}.py").read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                deps |= {node.module} if node.module else {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("dmpc_analysis"):
                deps |= {node.module.split(".")[1]} if "." in node.module else {a.name for a in node.names}
        out[m] = {d.split(".")[0] for d in deps} & mods
    return out


def test_the_package_has_no_import_cycle():
    graph = package_imports()
    assert "replay" in graph["run_plots"] and "run_plots" not in graph["replay"]

    def visit(m, path):
        assert m not in path, f"import cycle: {' -> '.join(path + [m])}"
        for d in graph[m]:
            visit(d, path + [m])
    for m in graph:
        visit(m, [])


# ---- B2: fates and kinds from the log's tables ----------------------------------------

def test_no_hand_kept_list_of_fates_in_the_figures_or_the_viewer():
    for path in [PACKAGE / "run_plots.py", PACKAGE / "replay.py"] + sorted(PACKAGE.rglob("*.js")):
        text = path.read_text(encoding="utf-8")
        assert "random_loss" not in text and "burst_loss" not in text, path


# A code one past the fates dmpcsim writes (14 of them: 0 delivered .. 13 mac_queue_expired;
# the fixture checks it against the log).
NEW = 14


@pytest.fixture(scope="module")
def new_fate(crash, tmp_path_factory):
    """The crash log with a fate the simulator does not have: its random losses renamed
    'jammed' under a new code, one past the log's last."""
    from log_copies import damaged_copy
    log, _, _ = crash
    with sqlite3.connect(log) as c:
        assert c.execute("SELECT max(fate) + 1 FROM fates").fetchone()[0] == NEW, "NEW must be one past the log's fates"
    d = tmp_path_factory.mktemp("newfate")
    bad = damaged_copy(log, d / "run.sqlite", [
        f"INSERT INTO fates VALUES ({NEW}, 'jammed')",
        f"UPDATE broadcasts SET decisions = replace(decisions, ',2]', ',{NEW}]') WHERE decisions LIKE '%,2]%'",
        f"UPDATE arrivals SET fate = {NEW} WHERE fate = 2"])
    return bad, d


def test_a_fate_the_table_adds_shows_in_the_fates_figure_and_the_viewer(new_fate):
    from dmpc_analysis import logdata, replay
    log, d = new_fate
    c = sqlite3.connect(log)
    expected = c.execute(f"SELECT count(*) FROM broadcasts b, json_each(b.decisions) j "
                         f"WHERE json_extract(j.value, '$[1]') = {NEW}").fetchone()[0]
    expected += c.execute(f"SELECT count(*) FROM arrivals WHERE fate = {NEW}").fetchone()[0]
    assert expected > 100
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    db = logdata.open_log(log)
    from dmpc_analysis import Run
    paths, (_, counts) = run_plots.write_figure(Run.from_connection(db), "message_fates", d, plt)  # the figure alone
    assert "jammed" in counts and counts["jammed"].sum() == expected and "random_loss" not in counts
    assert "jammed" in paths[1].read_text()
    rd = replay.replay_data(logdata.open_log(log), "detail")
    assert rd["meta"]["fates"][NEW] == "jammed"
    colour = rd["meta"]["fate_colors"]["jammed"]
    assert colour.startswith("#") and colour not in ("#000000", logdata.FATE_COLORS["delivered"])
    fates = replay._b64  # the decisions carry the new code
    import base64
    import numpy as np
    codes = np.frombuffer(base64.b64decode(rd["msg"]["fate"]["b"]), dtype=np.uint8)
    assert (codes == NEW).sum() == expected
    assert rd["meta"]["kinds"] == [r[0] for r in c.execute("SELECT name FROM message_kinds ORDER BY kind")]
    del fates


# ---- B1: staleness beside the losses --------------------------------------------------

def test_stale_messages_are_in_the_summary_table_and_the_viewer_data(crash):
    from dmpc_analysis import logdata, replay
    import base64
    import numpy as np
    log, out, _ = crash
    c = sqlite3.connect(log)
    stale = c.execute("SELECT count(*) FROM records WHERE kind = 'msg.stale'").fetchone()[0]
    assert stale > 0
    index = (out / "index.html").read_text()
    row = index[index.index("lost (by cause)"):]
    assert f"<th>stale (delivered after their waiting window, thrown away)</th><td>{stale}</td>" in row[:400]
    per_cycle = dict(c.execute("SELECT a, count(*) FROM records WHERE kind = 'msg.stale' GROUP BY a"))
    for mode in ("detail", "aggregated"):
        d = replay.replay_data(logdata.open_log(log), mode)
        got = np.frombuffer(base64.b64decode(d["stale_per_cycle"]["b"]), dtype="<u4")
        cycles = np.frombuffer(base64.b64decode(d["cycles"]["b"]), dtype="<i4")
        assert d["meta"]["stale_total"] == stale and got.sum() == stale
        if d["meta"]["cycle_stride"] == 1:
            assert {int(k): int(v) for k, v in zip(cycles, got) if v} == per_cycle


# ---- B6: fault times on the time series, components of the graph ----------------------

def test_fault_times_are_marked_on_the_time_series(crash):
    log, out, _ = crash
    c = sqlite3.connect(log)
    rows = c.execute("SELECT t_ns, kind, a FROM topology ORDER BY t_ns").fetchall()
    assert rows and rows[0][1] == "node_crash"
    from dmpc_analysis import logdata
    faults = run_plots.fault_times(logdata.open_log(log))
    assert [f[0] for f in faults] == [r[0] * 1e-9 for r in rows]
    for name in ("theta", "min_distance", "max_phi", "residuals", "message_fates", "comm_graph"):
        svg = (out / f"{name}.svg").read_text()
        assert f"node_crash {rows[0][2]}" in svg and "fault (topology)" in svg, name
    assert "node_crash" not in (out / "trajectories.svg").read_text()


def test_the_comm_graph_gives_its_connected_component_count(crash):
    log, out, data = crash
    c = sqlite3.connect(log)
    n = c.execute("SELECT count(*) FROM robots").fetchone()[0]
    t, _, _, _ = data["comm_graph"]
    starts = [r[0] for r in c.execute(
        "SELECT cycle FROM messages WHERE dst IS NULL AND kind = 1 GROUP BY cycle ORDER BY cycle")]
    delivered = {}
    for cycle, s, d in c.execute("SELECT cycle, src, dst FROM messages WHERE kind = 1 AND fate = 'delivered'"):
        delivered.setdefault(cycle, []).append((s, d))
    expected = []
    for cycle in starts:  # components by breadth-first search over the delivered beacons
        adj = {i: set() for i in range(n)}
        for s, d in delivered.get(cycle, []):
            adj[s].add(d)
            adj[d].add(s)
        seen, count = set(), 0
        for i in range(n):
            if i not in seen:
                count += 1
                todo = [i]
                while todo:
                    j = todo.pop()
                    if j not in seen:
                        seen.add(j)
                        todo.extend(adj[j])
        expected.append(count)
    got = run_plots.component_counts(n, data["comm_graph"][3])
    assert len(got) == len(t) == len(expected) and got.tolist() == expected
    assert max(expected) > 1  # the crashed robot is cut off
    assert "connected components" in (out / "comm_graph.svg").read_text()


# ---- B8: an interpreter without numpy or matplotlib -------------------------------------

def test_an_interpreter_without_numpy_gets_one_line_naming_it(crash, tmp_path):
    """DMPC_PYTHON naming a bare Python (a venv without the system's packages)."""
    venv = tmp_path / "bare"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    bare = venv / "bin" / "python3"
    assert subprocess.run([str(bare), "-c", "import numpy"], capture_output=True).returncode != 0
    log, _, _ = crash
    r = subprocess.run([str(bare), str(ROOT / "analysis" / "report.py"), "-o", str(tmp_path / "out"), "--", str(log)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("dmpcsim report: error: "), r.stderr
    assert "numpy" in lines[0] and str(bare) in lines[0]
    assert not (tmp_path / "out").exists()


# ---- B7: sweep figures with a string-valued axis --------------------------------------

@pytest.fixture(scope="module")
def model_sweep(tmp_path_factory):
    d = tmp_path_factory.mktemp("msweep")
    f = d / "s.textproto"
    f.write_text(f'name: "m"\nbase: "{ROOT / "scenarios" / "paper.textproto"}"\nset: "duration_s=1"\n'
                 'set: "network.loss.mean_burst=5"\n'
                 'axes { field: "network.loss.model" values: ["\\"bernoulli\\"", "\\"gilbert_elliott\\""] name: "model" }\n'
                 'axes { field: "network.loss.p" values: ["0.1", "0.3"] name: "loss" zip: "rate" }\n'
                 'axes { field: "network.loss.mean_loss" values: ["0.1", "0.3"] name: "ge_loss" zip: "rate" }\n'
                 'seeds: 2\n')
    r = subprocess.run([DMPCSIM, "sweep", str(f), "-j", "1", "--out", str(d / "out"), "--quiet"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return d / "out"


def test_a_string_axis_is_drawn_as_categories_without_quotes(model_sweep, tmp_path, monkeypatch):
    from matplotlib.collections import PolyCollection
    from dmpc_analysis import sweep_plots
    figs = {}
    orig = sweep_plots.save_figure

    def keep(fig, outdir, name):
        figs[name] = fig
        return orig(fig, outdir, name)
    monkeypatch.setattr(sweep_plots, "save_figure", keep)
    sweep_plots.report(model_sweep / "results.sqlite", tmp_path)
    c = sqlite3.connect(model_sweep / "results.sqlite")
    assert c.execute("SELECT label FROM axis_values WHERE axis = 0 ORDER BY position").fetchall() == \
        [('bernoulli',), ('gilbert_elliott',)]  # stored bare since #29 (the figures strip an older results' quotes too)
    ax = figs["sweep_min_distance_m_vs_model"].axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["bernoulli", "gilbert_elliott"]
    means = [l for l in ax.get_lines() if not l.get_label().startswith("_")]
    assert means and all(l.get_linestyle() == "None" for l in means), "categories are not joined by lines"
    assert not any(isinstance(col, PolyCollection) for col in ax.collections), "no band between categories"
    ax = figs["sweep_min_distance_m_vs_loss"].axes[0]  # the numeric axis keeps its lines, the legend loses the quotes
    labels = [l.get_label() for l in ax.get_lines() if not l.get_label().startswith("_")]
    assert labels == ["model = bernoulli", "model = gilbert_elliott"]
    assert all(l.get_linestyle() != "None" for l in ax.get_lines() if not l.get_label().startswith("_"))


def test_sweep_captions_say_how_many_converged_and_warn_of_n_2(model_sweep, tmp_path):
    from dmpc_analysis import sweep_plots
    sweep_plots.report(model_sweep / "results.sqlite", tmp_path)
    index = (tmp_path / "index.html").read_text()
    c = sqlite3.connect(model_sweep / "results.sqlite")
    ok, converged = c.execute("SELECT count(*), count(convergence_time_s) FROM runs WHERE status = 'ok'").fetchone()
    assert ok == 8
    captions = [line for line in index.splitlines() if "<figcaption>" in line]
    conv = [x for x in captions if "<figcaption>convergence time against" in x]
    assert conv and all(f"{converged} of {ok} runs converged" in x for x in conv), conv
    dist = [x for x in captions if "<figcaption>minimum distance against model" in x]
    assert dist and all("n = 2 runs" in x for x in dist)


# ---- B4: the viewer's script in files ---------------------------------------------------

def test_the_viewer_script_is_in_files_inlined_into_one_page(crash):
    from dmpc_analysis import replay
    _, out, _ = crash
    assert not (PACKAGE / "replay.js").exists(), "the 832-line function is split"
    files = [PACKAGE / "viewer" / f for f in replay.VIEWER_SCRIPTS]
    assert len(files) >= 5 and all(f.is_file() for f in files)
    assert max(len(f.read_text(encoding="utf-8").splitlines()) for f in files) < 260
    page = (out / "replay.html").read_text(encoding="utf-8")
    assert "<script src" not in page and "import " not in page.split("replay-data")[0]  # self-contained
    for f in files:  # each file's code is in the page, in order
        body = f.read_text(encoding="utf-8").replace("</script", "<\\/script")
        assert body in page, f.name
    at = [page.index(f.read_text(encoding="utf-8")[:300]) for f in files]
    assert at == sorted(at)
