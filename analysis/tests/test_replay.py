"""Browser tests of replay.html (docs/VIEWER.md): the page is opened in headless Chromium
through Selenium, driven through its controls and its window.replay API, and what it
shows is compared with SQL queries of the same log. Any JavaScript error in the browser's
console fails the test. Skipped only when Chromium, ChromeDriver or Selenium is absent
(cmake/setup-debian.sh installs them)."""
import io
import json
import math
import os
import pathlib
import shutil
import sqlite3
import subprocess
import sys
import tempfile
import time
from collections import Counter, defaultdict

import pytest

ROOT = pathlib.Path(os.environ.get("DMPC_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(ROOT / "analysis"))

from dmpc_analysis import replay  # noqa: E402

DMPCSIM = os.environ.get("DMPCSIM", str(ROOT / "build" / "app" / "dmpcsim"))
CHROMIUM = next((p for p in (shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome")) if p), None)
CHROMEDRIVER = shutil.which("chromedriver") or ("/usr/bin/chromedriver" if os.path.exists("/usr/bin/chromedriver") else None)
try:
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
except ImportError:  # pragma: no cover
    webdriver = None

pytestmark = pytest.mark.skipif(
    webdriver is None or CHROMIUM is None or CHROMEDRIVER is None,
    reason="the browser tests need chromium, chromedriver and python3-selenium (cmake/setup-debian.sh)")

FLOAT32_TOL = 1e-5  # positions are stored as float32 in detail mode (about 7 digits; |x| < 10 m)


def make_log(directory, scenario, *sets):
    log = directory / ("-".join([scenario, *sets]).replace("=", "_").replace("/", "_") + ".sqlite")
    assert not log.exists(), f"{log}: each log is made once"
    args = [DMPCSIM, "run", ROOT / "scenarios" / f"{scenario}.textproto", "--quiet", "--db", log]
    for s in sets:
        args += ["--set", s]
    r = subprocess.run(list(map(str, args)), capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return log


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("replay")


@pytest.fixture(scope="module")
def loss_log(work):
    return make_log(work, "paper_loss10", "duration_s=6")


@pytest.fixture(scope="module")
def loss_page(loss_log, work):
    """replay.html as `dmpcsim report` writes it."""
    out = work / "report"
    r = subprocess.run([DMPCSIM, "report", str(loss_log), "-o", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return out / "replay.html"


@pytest.fixture(scope="module")
def browser():
    o = webdriver.ChromeOptions()
    for a in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
              "--disable-background-networking", "--disable-component-update", "--disable-sync",
              "--force-device-scale-factor=1", "--window-size=1400,1000"):
        o.add_argument(a)
    profile = tempfile.mkdtemp(prefix="dmpc-chromium-")
    o.add_argument(f"--user-data-dir={profile}")
    o.binary_location = CHROMIUM
    o.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    d = webdriver.Chrome(service=Service(CHROMEDRIVER), options=o)
    try:
        yield d
    finally:
        d.quit()
        shutil.rmtree(profile, ignore_errors=True)


@pytest.fixture
def page(browser):
    """Opens a page; after the test, fails on any error in the browser's console."""
    def open_(path):
        browser.get(pathlib.Path(path).resolve().as_uri())
        assert browser.execute_script("return !!(window.replay && window.replay.ready)"), console_errors(browser)
        return browser

    yield open_
    errors = console_errors(browser)
    assert not errors, f"JavaScript errors in the browser console: {errors}"


def console_errors(browser):
    return [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]


def db(path):
    return sqlite3.connect(f"file:{path}?mode=ro", uri=True)


def sql_positions(c, t_s):
    t_ns = round(t_s * 1e9)
    rows = c.execute("SELECT robot, x_m, y_m, theta1_m_s, theta2_m_s, max(t_ns) FROM states WHERE t_ns <= ? GROUP BY robot "
                     "ORDER BY robot", (t_ns,)).fetchall()
    return {r[0]: r[1:5] for r in rows}


def sql_cycle(c, t_s):
    return c.execute("SELECT max(a) FROM (SELECT a, min(t_ns) AS t FROM records WHERE kind = 'cycle.begin' GROUP BY a) "
                     "WHERE t <= ?", (round(t_s * 1e9),)).fetchone()[0]


def sql_edges(c, cycle, where=""):
    """{(src, dst): {fate: count}} of the receiver decisions on the cycle's messages."""
    out = defaultdict(dict)
    for s, d, f, n in c.execute("SELECT src, dst, fate, count(*) FROM messages WHERE dst IS NOT NULL AND cycle = ? "
                                f"{where} GROUP BY src, dst, fate", (cycle,)):
        out[(s, d)][f] = n
    return dict(out)


def page_edges(st):
    return {(e["src"], e["dst"]): e["fates"] for e in st["edges"]}


def move_slider(browser, value):
    """Moves the slider as a user does: sets its value and fires the input event."""
    browser.execute_script(
        "const s = document.getElementById('slider'); s.value = arguments[0];"
        "s.dispatchEvent(new Event('input'));", value)
    return browser.execute_script("return window.replay.current()")


# ---- the page ----------------------------------------------------------------------------

def test_report_writes_one_self_contained_replay_page(loss_page):
    text = loss_page.read_text(encoding="utf-8")
    assert text.startswith("<!DOCTYPE html>")
    import re
    assert not re.search(r"""(src|href)\s*=\s*["']?\s*(https?:|//)""", text, re.I), "no network resources"
    assert "<link" not in text.lower() and "<script src" not in text.lower()
    assert "replay.html" in (loss_page.parent / "index.html").read_text(), "index.html links to it"


def test_slider_positions_show_the_logged_positions_and_message_fates(page, loss_page, loss_log):
    b = page(loss_page)
    c = db(loss_log)
    n_cycles = c.execute("SELECT count(DISTINCT a) FROM records WHERE kind = 'cycle.begin'").fetchone()[0]
    assert int(b.find_element(By.ID, "slider").get_attribute("max")) == n_cycles - 1
    checked_loss = False
    for value in (0, 7, 31, 44, n_cycles - 1):
        cur = move_slider(b, value)
        st = b.execute_script("return window.replay.state(arguments[0])", cur["t"])
        assert st["cycle"] == cur["cycle"] == sql_cycle(c, cur["t"])
        want = sql_positions(c, cur["t"])
        assert len(st["positions"]) == len(want)
        for p in st["positions"]:
            x, y, th1, th2 = want[p["robot"]]
            assert p["x"] == pytest.approx(x, abs=FLOAT32_TOL) and p["y"] == pytest.approx(y, abs=FLOAT32_TOL)
            assert p["theta1"] == pytest.approx(th1, abs=FLOAT32_TOL) and p["theta2"] == pytest.approx(th2, abs=FLOAT32_TOL)
        # Collisions and near misses: the pairs closer than 1.1 * 2r at the sample.
        r = c.execute("SELECT radius_m FROM robots").fetchone()[0]
        close = {(i, j) for i in want for j in want if i < j and
                 math.dist(want[i][:2], want[j][:2]) < replay.NEAR_MISS_FACTOR * 2 * r}
        assert {(p[0], p[1]) for p in st["collisions"] + st["near_misses"]} == close
        assert all(p[2] < 2 * r for p in st["collisions"]) and all(p[2] >= 2 * r for p in st["near_misses"])
        edges = sql_edges(c, st["cycle"])
        assert page_edges(st) == edges and edges
        checked_loss |= any("random_loss" in f for f in edges.values())
        # Within the cycle: the beacons, and each ADMM iteration's update and consensus messages.
        beacons = b.execute_script("return window.replay.state(arguments[0], {iteration: -1})", cur["t"])
        assert page_edges(beacons) == sql_edges(c, st["cycle"], "AND kind = 1")
        it2 = b.execute_script("return window.replay.state(arguments[0], {iteration: 2})", cur["t"])
        assert page_edges(it2) == sql_edges(c, st["cycle"], "AND kind IN (2, 3) AND iteration = 2")
    assert checked_loss, "some checked cycle has a random loss"
    # A time between two plant samples shows the earlier sample.
    st = b.execute_script("return window.replay.seek(3.04)")
    assert st["sample_t"] == pytest.approx(3.0) and st["positions"][0]["x"] == pytest.approx(
        sql_positions(c, 3.04)[0][0], abs=FLOAT32_TOL)


def test_the_step_buttons_go_through_the_phases_of_a_cycle(page, loss_page, loss_log):
    b = page(loss_page)
    n_max = db(loss_log).execute("SELECT max(iteration) + 1 FROM admm").fetchone()[0]
    b.execute_script("window.replay.seekCycle(10)")
    seen = []
    for _ in range(n_max + 2):
        b.find_element(By.ID, "b-inext").click()
        cur = b.execute_script("return window.replay.current()")
        seen.append((cur["cycle"], cur["iteration"]))
    assert seen == [(10, -1)] + [(10, k) for k in range(n_max)] + [(11, None)]
    b.find_element(By.ID, "b-cnext").click()
    assert b.execute_script("return window.replay.current()")["cycle"] == 12
    b.find_element(By.ID, "b-iprev").click()
    assert b.execute_script("return window.replay.current()")["cycle"] == 11
    assert "ADMM iteration" in b.find_element(By.ID, "clock").text


def test_playing_advances_time_and_pause_stops_it(page, loss_page):
    from selenium.webdriver.support.ui import Select
    b = page(loss_page)
    b.execute_script("window.replay.seek(1.0)")
    Select(b.find_element(By.ID, "speed")).select_by_value("2")
    b.find_element(By.ID, "b-play").click()
    assert b.execute_script("return window.replay.current().playing")
    # No wall-clock bound: wait (at most 20 s) until playing has moved the time on, then pause.
    deadline = time.monotonic() + 20
    while b.execute_script("return window.replay.current().t") <= 1.0 and time.monotonic() < deadline:
        time.sleep(0.05)
    if b.execute_script("return window.replay.current().playing"):  # (a stalled machine may reach the end first)
        b.find_element(By.ID, "b-play").click()
    cur = b.execute_script("return window.replay.current()")
    assert not cur["playing"] and 1.0 < cur["t"] <= 5.9, cur
    time.sleep(0.2)
    assert b.execute_script("return window.replay.current().t") == cur["t"], "pause stops the clock"


def test_clicking_a_robot_shows_its_panel_with_its_neighbours_and_inbox(page, loss_page, loss_log):
    b = page(loss_page)
    c = db(loss_log)
    st = b.execute_script("return window.replay.seek(4.0)")
    cycle = st["cycle"]
    # The robot with most neighbours this cycle, so that the panel has something to show.
    robot = c.execute("SELECT dst FROM messages WHERE cycle = ? AND kind = 1 AND fate = 'delivered' GROUP BY dst "
                      "ORDER BY count(*) DESC, dst LIMIT 1", (cycle,)).fetchone()[0]
    assert b.execute_script("return window.replay.current().selected") != robot or robot == 0
    canvas = b.find_element(By.ID, "view")
    x, y = b.execute_script("const p = window.replay.state(4.0).positions[arguments[0]];"
                            "return window.replay.project(p.x, p.y)", robot)
    size = canvas.size
    ActionChains(b).move_to_element_with_offset(canvas, round(x - size["width"] / 2), round(y - size["height"] / 2)).click().perform()
    assert b.execute_script("return window.replay.current().selected") == robot
    assert b.find_element(By.ID, "robot-pick").get_attribute("value") == str(robot)
    neighbours = [r[0] for r in c.execute(
        "SELECT DISTINCT src FROM messages WHERE cycle = ? AND dst = ? AND kind = 1 AND fate = 'delivered' ORDER BY src",
        (cycle, robot))]
    assert neighbours
    nb_text = b.find_element(By.ID, "nb-list").text
    assert nb_text.startswith(", ".join(map(str, neighbours)) + " ")
    counted = c.execute("SELECT b FROM records WHERE kind = 'cycle.begin' AND a = ? AND robot = ?", (cycle, robot)).fetchone()[0]
    assert f"the robot counted {counted}" in nb_text
    # The inbox: one row per sender, a delivered mark per delivered message.
    rows = b.find_elements(By.CSS_SELECTOR, "#inbox-table tr[data-src]")
    senders = {int(r.get_attribute("data-src")) for r in rows}
    want = {r[0] for r in c.execute("SELECT DISTINCT src FROM messages WHERE cycle = ? AND dst = ? AND fate <> 'out_of_range'",
                                    (cycle, robot))}
    assert senders == want | set(neighbours)
    for r in rows:
        j = int(r.get_attribute("data-src"))
        delivered = c.execute("SELECT count(*) FROM messages WHERE cycle = ? AND src = ? AND dst = ? AND fate = 'delivered'",
                              (cycle, j, robot)).fetchone()[0]
        assert len(r.find_elements(By.CSS_SELECTOR, "td.f-delivered")) == delivered, j
        lost = c.execute("SELECT count(*) FROM messages WHERE cycle = ? AND src = ? AND dst = ? AND fate NOT IN "
                         "('delivered', 'out_of_range')", (cycle, j, robot)).fetchone()[0]
        assert len(r.find_elements(By.CSS_SELECTOR, "td.f-lost")) == lost, j
    arrived = c.execute(
        f"SELECT count(*) FROM messages WHERE cycle = ? AND dst = ? AND kind IN (2, 3) AND fate = 'delivered' "
        f"AND src IN ({','.join(map(str, neighbours))})", (cycle, robot)).fetchone()[0]
    assert b.find_element(By.ID, "inbox-arrived").text == str(arrived)
    # The sequence chart: an arrow per decision between the robot and its lanes.
    lines = b.find_elements(By.CSS_SELECTOR, "#seq-svg line[data-fate]")
    fates = Counter(l.get_attribute("data-fate") for l in lines)
    sent_to = {r[0] for r in c.execute("SELECT DISTINCT dst FROM messages WHERE cycle = ? AND src = ? AND dst IS NOT NULL "
                                       "AND fate <> 'out_of_range'", (cycle, robot))}
    lanes = {robot} | set(neighbours) | want | sent_to
    assert len(lanes) <= 12, "the chart shows them all"
    lane_list = ",".join(map(str, sorted(lanes)))
    q = c.execute(f"SELECT fate, count(*) FROM messages WHERE cycle = ? AND dst IS NOT NULL AND "
                  f"((src = ? AND dst IN ({lane_list})) OR (dst = ? AND src IN ({lane_list}))) GROUP BY fate",
                  (cycle, robot, robot))
    assert fates == Counter(dict(q.fetchall()))


def _pixels(browser):
    from PIL import Image
    img = Image.open(io.BytesIO(browser.get_screenshot_as_png())).convert("RGB")
    rect = browser.execute_script("const r = document.getElementById('view').getBoundingClientRect(); return [r.left, r.top]")
    return img, rect


def _rgb(hexcolor):
    return tuple(int(hexcolor[k:k + 2], 16) for k in (1, 3, 5))


def test_the_screenshot_shows_each_robot_where_the_state_says(page, loss_page):
    b = page(loss_page)
    for t in (0.0, 2.5, 5.9):
        st = b.execute_script("return window.replay.seek(arguments[0])", t)
        img, (left, top) = _pixels(b)
        colors = set()
        for p in st["positions"]:
            x, y = b.execute_script("return window.replay.project(arguments[0], arguments[1])", p["x"], p["y"])
            want = _rgb(b.execute_script("return window.replay.robotColor(arguments[0])", p["robot"]))
            colors.add(want)
            got = img.getpixel((round(left + x), round(top + y)))
            assert max(abs(g - w) for g, w in zip(got, want)) <= 12, (t, p["robot"], got, want)
        # Zoomed in on one robot, it is still drawn where the projection says.
        r = st["positions"][3]
        x, y = b.execute_script("window.replay.focus(3, 2.0); return window.replay.project(arguments[0], arguments[1])",
                                r["x"], r["y"])
        img, (left, top) = _pixels(b)
        want = _rgb(b.execute_script("return window.replay.robotColor(3)"))
        got = img.getpixel((round(left + x), round(top + y)))
        assert abs(x - 360) < 2 and max(abs(g - w) for g, w in zip(got, want)) <= 12, (got, want)
        b.execute_script("window.replay.resetView()")
        img, (left, top) = _pixels(b)
        # A point away from every robot is not drawn in any robot's colour.
        bx0, by0 = st and b.execute_script("return window.replay.meta.bbox.slice(0, 2)")
        x, y = b.execute_script("return window.replay.project(arguments[0], arguments[1])", bx0 + 0.05, by0 + 0.05)
        assert img.getpixel((round(left + x), round(top + y))) not in colors


def test_collisions_and_near_misses_are_the_close_pairs_of_the_log_and_drawn_red(page, work):
    # Heavy loss and one ADMM iteration per cycle: this run has collisions from t = 0.1 s.
    log = make_log(work, "paper_loss10", "network.loss.p=0.4", "admm.n_max=1", "duration_s=4")
    out = work / "collisions.html"
    replay.write_replay(replay.open_log(log), out)
    b = page(out)
    c = db(log)
    r = c.execute("SELECT radius_m FROM robots").fetchone()[0]
    lim = replay.NEAR_MISS_FACTOR * 2 * r
    want = defaultdict(dict)
    for t_ns, i, j, d2 in c.execute(
            "SELECT a.t_ns, a.robot, b.robot, (a.x_m - b.x_m) * (a.x_m - b.x_m) + (a.y_m - b.y_m) * (a.y_m - b.y_m) "
            "FROM states a JOIN states b ON a.t_ns = b.t_ns AND a.robot < b.robot"):
        if d2 < lim * lim:
            want[t_ns][(i, j)] = math.sqrt(d2)
    assert any(d < 2 * r for pairs in want.values() for d in pairs.values()), "the run has collisions"
    times = [t for (t,) in c.execute("SELECT DISTINCT t_ns FROM states ORDER BY t_ns")]
    got = b.execute_script("""
        return arguments[0].map(t => { const st = window.replay.state(t * 1e-9);
                                       return [st.collisions, st.near_misses]; });""", times)
    for t_ns, (col, near) in zip(times, got):
        pairs = want.get(t_ns, {})
        assert {(p[0], p[1]) for p in col} == {k for k, d in pairs.items() if d < 2 * r}, t_ns
        assert {(p[0], p[1]) for p in near} == {k for k, d in pairs.items() if d >= 2 * r}, t_ns
    # On screen: the safety circles of a colliding pair are filled red.
    t_ns = next(t for t in times if any(d < 2 * r for d in want.get(t, {}).values()))
    i, j = next(k for k, d in want[t_ns].items() if d < 2 * r)
    st = b.execute_script("return window.replay.seek(arguments[0])", t_ns * 1e-9)
    img, (left, top) = _pixels(b)
    for robot, other in ((i, j), (j, i)):
        p, q = st["positions"][robot], st["positions"][other]
        # a point inside the circle, away from the disc and from the other robot
        dx, dy = p["x"] - q["x"], p["y"] - q["y"]
        n = math.hypot(dx, dy) or 1.0
        x, y = b.execute_script("return window.replay.project(arguments[0], arguments[1])",
                                p["x"] + 0.8 * r * dx / n, p["y"] + 0.8 * r * dy / n)
        red, green, blue = img.getpixel((round(left + x), round(top + y)))
        assert red > green + 25 and red > blue + 25, (robot, (red, green, blue))


# ---- the aggregated mode and other scenarios ------------------------------------------

def test_above_the_budget_the_page_aggregates_per_cycle_and_edge_and_still_matches_sql(page, loss_log, work):
    out = work / "aggregated.html"
    # A budget just below the size of the page with message detail.
    detail = len(json.dumps(replay.replay_data(replay.open_log(loss_log), "detail")))
    size, mode = replay.write_replay(replay.open_log(loss_log), out, "auto", budget_bytes=replay.TEMPLATE_BYTES + detail - 100)
    assert mode == "aggregated" and size == out.stat().st_size
    assert b"cycle_stride\":1" in out.read_bytes(), "aggregates per cycle fit"
    b = page(out)
    c = db(loss_log)
    assert b.execute_script("return window.replay.meta.mode") == "aggregated"
    for t in (0.5, 3.0, 5.5):
        st = b.execute_script("return window.replay.seek(arguments[0])", t)
        edges = sql_edges(c, st["cycle"])
        kept = {k: v for k, v in edges.items() if set(v) != {"out_of_range"}}
        assert page_edges(st) == kept and kept
        oor = c.execute("SELECT count(*) FROM messages WHERE cycle = ? AND fate = 'out_of_range'", (st["cycle"],)).fetchone()[0]
        assert st["out_of_range_total"] == oor
        # Positions are quantized to 16 bits over their range.
        for p in st["positions"]:
            x, y, _, _ = sql_positions(c, t)[p["robot"]]
            assert p["x"] == pytest.approx(x, abs=2e-4) and p["y"] == pytest.approx(y, abs=2e-4)
    b.execute_script("window.replay.select(3)")
    assert b.find_elements(By.CSS_SELECTOR, "#inbox-table tr[data-src]")
    assert "aggregated" in b.find_element(By.ID, "seq").text


def test_a_tighter_budget_aggregates_over_several_cycles(page, loss_log, work):
    out = work / "strided.html"
    # A budget just below the size of the aggregates per cycle.
    per_cycle = len(json.dumps(replay.replay_data(replay.open_log(loss_log), "aggregated")))
    budget = replay.TEMPLATE_BYTES + per_cycle - 100
    size, mode = replay.write_replay(replay.open_log(loss_log), out, "auto", budget_bytes=budget)
    assert mode == "aggregated" and size <= budget
    b = page(out)
    c = db(loss_log)
    stride = b.execute_script("return window.replay.meta.cycle_stride")
    assert stride > 1
    cycles = b.execute_script("return window.replay.cycles()")
    assert cycles[:2] == [0, stride]
    st = b.execute_script("return window.replay.seekCycle(arguments[0])", cycles[1])
    edges = defaultdict(dict)
    for s, d, f, n in c.execute("SELECT src, dst, fate, count(*) FROM messages WHERE dst IS NOT NULL AND cycle >= ? "
                                "AND cycle < ? GROUP BY src, dst, fate", (cycles[1], cycles[2])):
        edges[(s, d)][f] = n
    assert page_edges(st) == {k: v for k, v in edges.items() if set(v) != {"out_of_range"}}


def test_counts_pooled_over_many_cycles_are_exact_not_saturated(loss_log):
    # With the tightest stride, a block pools up to 100 cycles: an edge's delivered count
    # passes 255, which a one-byte count would cap (the page then showed ~14 % loss for
    # 10 %). Decoded here as the page decodes them, every block's counts are SQL's.
    import base64
    import numpy as np
    d = replay.replay_data(replay.open_log(loss_log), "aggregated", budget_bytes=1)  # the largest stride
    agg, meta = d["agg"], d["meta"]
    stride, fates = meta["cycle_stride"], meta["fates"]
    assert stride >= 50

    def dec(e):
        return np.frombuffer(base64.b64decode(e["b"]), dtype="<" + e["t"])
    off, src, dst = dec(agg["off"]), dec(agg["src"]), dec(agg["dst"])
    counts = dec(agg["counts"]).reshape(-1, len(fates))
    assert counts.max() > 255, "the check needs a count above one byte"
    c = db(loss_log)
    cycles = [r[0] for r in c.execute("SELECT DISTINCT cycle FROM messages ORDER BY cycle")]
    kept = cycles[::stride]
    for b, lo in enumerate(kept):
        hi = kept[b + 1] if b + 1 < len(kept) else cycles[-1] + 1
        want = Counter()
        for s_, d_, f, n in c.execute("SELECT src, dst, fate, count(*) FROM messages WHERE dst IS NOT NULL AND fate <> "
                                      "'out_of_range' AND cycle >= ? AND cycle < ? GROUP BY 1, 2, 3", (lo, hi)):
            want[(s_, d_, f)] = n
        got = Counter()
        for r in range(off[b], off[b + 1]):
            for q, f in enumerate(fates):
                if f != "out_of_range" and counts[r, q]:
                    got[(int(src[r]), int(dst[r]), f)] = int(counts[r, q])
        assert got == want, f"block {b} (cycles {lo}..{hi})"


def test_the_console_check_catches_a_javascript_error(browser, work):
    bad = work / "bad.html"
    bad.write_text("<!DOCTYPE html><html><body><script>null.x = 1;</script></body></html>")
    browser.get(bad.as_uri())
    errors = console_errors(browser)
    assert errors and "TypeError" in errors[0]["message"]


@pytest.mark.parametrize("scenario,duration", [("paper_burst", 8), ("paper_crash", 17), ("paper_latency", 8),
                                               ("paper_linkfail", 21)])
def test_every_cycle_of_other_scenarios_shows_the_logged_fates_without_errors(page, work, scenario, duration):
    log = make_log(work, scenario, f"duration_s={duration}")
    out = work / f"{scenario}.html"
    replay.write_replay(replay.open_log(log), out)
    b = page(out)
    totals = b.execute_script("""
        const r = window.replay, tot = {}, cycles = r.cycles(), times = r.cycleTimes();
        cycles.forEach((cy, k) => {
          const st = r.state(times[k]);
          for (const e of st.edges) for (const f in e.fates) tot[f] = (tot[f] || 0) + e.fates[f];
          if (k % 10 === 0) { r.seekCycle(cy); r.stepIteration(1); r.stepIteration(1); }
        });
        for (let i = 0; i < r.meta.robots; i++) r.select(i);
        return tot;""")
    c = db(log)
    for robot, t_ns in c.execute("SELECT robot, t_ns FROM records WHERE kind = 'robot.crash'"):
        st = b.execute_script("return window.replay.seek(arguments[0])", t_ns * 1e-9 + 0.5)
        assert st["positions"][robot]["down"] and not st["positions"][(robot + 1) % len(st["positions"])]["down"]
    want = dict(c.execute("SELECT fate, count(*) FROM messages WHERE dst IS NOT NULL AND cycle IN "
                          "(SELECT a FROM records WHERE kind = 'cycle.begin') GROUP BY fate").fetchall())
    assert totals == want


def test_stale_messages_show_beside_the_losses_and_a_hash_opens_at_its_time(loss_log, loss_page, page):
    """Issue #29: the stale count of the cycle (msg.stale) in state() and on the clock
    line beside the loss share; replay.html#t=2.5 opens at t = 2.5 s."""
    c = db(loss_log)
    per_cycle = dict(c.execute("SELECT a, count(*) FROM records WHERE kind = 'msg.stale' GROUP BY a"))
    assert per_cycle
    b = page(loss_page)
    for cycle in sorted(per_cycle)[:5] + [0]:
        b.execute_script(f"window.replay.seekCycle({cycle})")
        st = b.execute_script("return window.replay.state(window.replay.current().t)")
        assert st["stale"] == per_cycle.get(cycle, 0), cycle
        clock = b.find_element(By.ID, "clock").text
        assert f"stale {per_cycle.get(cycle, 0)}" in clock and "lost " in clock
    b.get(pathlib.Path(loss_page).resolve().as_uri() + "#t=2.5")
    assert b.execute_script("return !!(window.replay && window.replay.ready)")
    cur = b.execute_script("return window.replay.current()")
    assert cur["t"] == pytest.approx(2.5) and cur["cycle"] == sql_cycle(c, 2.5)


# ---- the shared radio channel (network.channel.mac dcf; docs/VIEWER.md) ---------------------

@pytest.fixture(scope="module")
def wifi_log(work):
    return make_log(work, "paper_wifi", "duration_s=2")


@pytest.fixture(scope="module")
def wifi_page(wifi_log, work):
    out = work / "wifi.html"
    replay.write_replay(replay.open_log(wifi_log), out)  # this tree's viewer (dmpcsim report runs the built one's)
    return out


def sql_air(c, t_ns):
    """The frames on the air at t_ns (t_start <= t < t_end): {(src, kind name, iteration, t_start_s, t_end_s, lost)}."""
    return {(s, k, it, a / 1e9, e / 1e9, lost) for s, k, it, a, e, lost in c.execute(
        "SELECT f.src, m.name, f.iteration, f.t_start_ns, f.t_end_ns, f.lost_to_traffic FROM air_frames f "
        "JOIN message_kinds m ON m.kind = f.kind WHERE f.t_start_ns <= ? AND f.t_end_ns > ?", (t_ns, t_ns))}


def page_air(st):
    return {(a["src"], a["kind"], a["iteration"], a["t_start"], a["t_end"], a["lost_to_traffic"]) for a in st["air"]}


def ring_pixels(b, img, left, top, robot, colour, r0=6, r1=26):
    """Pixels of `colour` (within 8 per channel) in the annulus r0..r1 px around the robot's disc."""
    p = b.execute_script("const p = window.replay.state(window.replay.current().t).positions[arguments[0]];"
                         "return window.replay.project(p.x, p.y)", robot)
    n = 0
    for dx in range(-r1, r1 + 1):
        for dy in range(-r1, r1 + 1):
            if r0 * r0 <= dx * dx + dy * dy <= r1 * r1:
                got = img.getpixel((round(left + p[0] + dx), round(top + p[1] + dy)))
                n += max(abs(g - w) for g, w in zip(got, colour)) <= 8
    return n


def test_channel_frames_on_the_air_are_the_logs_and_ringed_on_their_senders(page, wifi_page, wifi_log):
    c = db(wifi_log)
    b = page(wifi_page)
    (n_frames,), = c.execute("SELECT count(*) FROM air_frames").fetchall()
    ch = b.execute_script("return window.replay.channel()")
    assert ch["frames"] == ch["frames_kept"] == ch["frames_total"] == n_frames > 1000 and "all shown" in ch["note"]
    # the middle of: a frame a neighbour lost, one that all got, two on the air together, and a time without any
    lost = c.execute("SELECT (t_start_ns + t_end_ns) / 2 FROM air_frames WHERE lost_to_traffic > 0 LIMIT 1").fetchone()[0]
    clean, start, end = c.execute("SELECT (t_start_ns + t_end_ns) / 2, t_start_ns, t_end_ns FROM air_frames "
                                  "WHERE lost_to_traffic = 0 AND cycle = 7 LIMIT 1").fetchone()
    both = c.execute("SELECT (max(a.t_start_ns, b.t_start_ns) + min(a.t_end_ns, b.t_end_ns)) / 2 FROM air_frames a "
                     "JOIN air_frames b ON a.event_seq < b.event_seq AND a.t_start_ns < b.t_end_ns AND "
                     "b.t_start_ns < a.t_end_ns LIMIT 1").fetchone()[0]
    none = 15 * 100_000_000 - 1_000_000  # 1 ms before the end of cycle 14: its phases are over
    assert not sql_air(c, none) and len(sql_air(c, both)) >= 2
    colours = {k: _rgb(v) for k, v in ch["colors"].items()}
    for t_ns in (lost, clean, both, none, start, end):  # on the air from its start, no longer at its end
        st = b.execute_script("return window.replay.seek(arguments[0])", t_ns / 1e9)
        assert page_air(st) == sql_air(c, t_ns), t_ns
        assert f"{len(st['air'])} on the air" in b.find_element(By.ID, "clock").text
        busy = c.execute("SELECT avg(busy_fraction) FROM channel_cycles WHERE cycle = ?", (st["cycle"],)).fetchone()[0]
        assert st["busy"]["mean"] == pytest.approx(busy, rel=1e-6)
        img, (left, top) = _pixels(b)
        for robot in range(8):
            on = [a for a in st["air"] if a["src"] == robot]
            want = colours["lost"] if any(a["lost_to_traffic"] for a in on) else colours["on_air"]
            found = ring_pixels(b, img, left, top, robot, want)
            assert (found > 20) == bool(on), (t_ns, robot, found)
    # frame steps: the next and the previous frame start
    b.execute_script("return window.replay.seek(arguments[0])", none / 1e9)
    nxt = c.execute("SELECT min(t_start_ns) FROM air_frames WHERE t_start_ns > ?", (none,)).fetchone()[0]
    b.find_element(By.ID, "b-fnext").click()
    cur = b.execute_script("return window.replay.current()")
    assert cur["t"] == nxt / 1e9 and page_air(b.execute_script("return window.replay.state(arguments[0])", cur["t"]))
    prev = c.execute("SELECT max(t_start_ns) FROM air_frames WHERE t_start_ns < ?", (nxt,)).fetchone()[0]
    b.find_element(By.ID, "b-fprev").click()
    assert b.execute_script("return window.replay.current().t") == prev / 1e9
    assert b.find_element(By.ID, "air").size["height"] > 40


def test_playing_slowly_moves_the_channel_frames_within_a_cycle(page, wifi_page):
    from selenium.webdriver.support.ui import Select
    b = page(wifi_page)
    b.execute_script("window.replay.seek(0.7065)")
    Select(b.find_element(By.ID, "speed")).select_by_value("0.01")
    b.find_element(By.ID, "b-play").click()
    first = b.find_element(By.ID, "clock").text
    deadline = time.monotonic() + 20
    while b.find_element(By.ID, "clock").text == first and time.monotonic() < deadline:
        time.sleep(0.05)
    later = b.find_element(By.ID, "clock").text
    b.find_element(By.ID, "b-play").click()
    assert later != first and " cycle 7/" in first and " cycle 7/" in later, (first, later)


def test_a_states_channel_log_shows_the_busy_fraction_and_the_ideal_channel_nothing_of_it(page, work, loss_log):
    states = work / "wifi-states.sqlite"
    r = subprocess.run([DMPCSIM, "run", str(ROOT / "scenarios" / "paper_wifi.textproto"), "--set", "duration_s=2",
                        "--quiet", "--db", str(states), "--db-level", "states"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = work / "wifi-states.html"
    replay.write_replay(replay.open_log(states), out)
    b = page(out)
    ch = b.execute_script("return window.replay.channel()")
    assert ch["frames"] == 0 and "not in this log" in ch["note"] and "not in this log" in b.find_element(By.ID, "runinfo").text
    st = b.execute_script("return window.replay.seekCycle(12)")
    assert "air" not in st and not b.find_elements(By.ID, "b-fnext")
    busy = db(states).execute("SELECT avg(busy_fraction) FROM channel_cycles WHERE cycle = 12").fetchone()[0]
    assert st["busy"]["mean"] == pytest.approx(busy, rel=1e-6) and ch["busy"]["mean"][12] == st["busy"]["mean"]
    # the ideal channel: no channel data, strip, buttons or speeds
    ideal = work / "ideal.html"
    replay.write_replay(replay.open_log(loss_log), ideal)
    b = page(ideal)
    assert b.execute_script("return window.replay.channel === undefined && window.replay.stepFrame === undefined")
    st = b.execute_script("return window.replay.seek(2.0)")
    assert "air" not in st and "busy" not in st and "on the air" not in b.find_element(By.ID, "clock").text
    assert not b.find_elements(By.ID, "air") and not b.find_elements(By.ID, "b-fprev")
    assert len(b.find_elements(By.CSS_SELECTOR, "#speed option")) == 6


def test_a_page_short_of_room_shows_the_frames_of_one_cycle_in_k_and_says_so(page, wifi_log, work, monkeypatch):
    c = db(wifi_log)
    out = work / "wifi-capped.html"
    frames = len(json.dumps(replay.replay_data(replay.open_log(wifi_log))["channel"]["frames"]))
    # room for a quarter of the frames: their share and floor of the (default) budget made that small
    monkeypatch.setattr(replay, "FRAME_SHARE", frames / 4 / replay.BUDGET_BYTES)
    monkeypatch.setattr(replay, "FRAME_FLOOR", frames / 4 / replay.BUDGET_BYTES)
    replay.write_replay(replay.open_log(wifi_log), out)
    b = page(out)
    ch = b.execute_script("return window.replay.channel()")
    k = ch["frame_stride"]
    assert k > 1 and ch["frames_kept"] < ch["frames_total"] and f"1 MPC cycle in {k}" in b.find_element(By.ID, "runinfo").text
    for cycle in (k, k + 1):  # a kept cycle's frames show, a left-out one's do not
        t_ns = c.execute("SELECT (t_start_ns + t_end_ns) / 2 FROM air_frames WHERE cycle = ? LIMIT 1", (cycle,)).fetchone()[0]
        st = b.execute_script("return window.replay.state(arguments[0])", t_ns / 1e9)
        want = {a for a in sql_air(c, t_ns)} if cycle % k == 0 else set()
        assert page_air(st) == want and (want or cycle % k), cycle


TRAFFIC_FATES = ("collision", "preamble_missed", "half_duplex")


def sql_robot_channel(c, robot, counts="messages"):
    """The robot's channel figures per cycle (of cycle.begin), as the panel plots them: from
    channel_cycles its busy fraction, frames sent and collided and receptions lost to the
    traffic (None: no sample), and per traffic fate its receptions lost (receiver decisions
    by the message's cycle; from `messages` at level full, `message_counts` at level states)."""
    cycles = [r[0] for r in c.execute("SELECT DISTINCT a FROM records WHERE kind = 'cycle.begin' ORDER BY a")]
    rows = {r[0]: r[1:] for r in c.execute("SELECT cycle, busy_fraction, frames_sent, frames_collided, rx_lost_to_traffic "
                                           "FROM channel_cycles WHERE robot = ?", (robot,))}
    if counts == "messages":
        q = "SELECT cycle, fate, count(*) FROM messages WHERE dst = ? GROUP BY cycle, fate"
    else:
        q = ("SELECT m.cycle, f.name, sum(m.messages) FROM message_counts m JOIN fates f ON f.fate = m.fate "
             "WHERE m.dst = ? GROUP BY m.cycle, f.name")
    lost = defaultdict(dict)
    for cycle, fate, n in c.execute(q, (robot,)):
        lost[fate][cycle] = n
    pick = lambda k: [rows[x][k] if x in rows else None for x in cycles]  # noqa: E731
    return {"cycles": cycles, "busy_fraction": pick(0), "frames_sent": pick(1), "frames_collided": pick(2),
            "rx_lost_to_traffic": pick(3), "lost": {f: [lost[f].get(x, 0) for x in cycles] for f in TRAFFIC_FATES}}


def canvas_pixels(b, canvas_id, colour, tol=8):
    """Pixels of `colour` (within tol per channel) on a canvas, read back from it."""
    return b.execute_script(
        "const g = document.getElementById(arguments[0]).getContext('2d'), c = arguments[1], tol = arguments[2];"
        "const d = g.getImageData(0, 0, g.canvas.width, g.canvas.height).data; let n = 0;"
        "for (let q = 0; q < d.length; q += 4) if (Math.abs(d[q] - c[0]) <= tol && Math.abs(d[q + 1] - c[1]) <= tol && "
        "Math.abs(d[q + 2] - c[2]) <= tol) n++; return n;", canvas_id, list(colour), tol)


def test_the_robot_panel_plots_the_selected_robots_own_channel_figures(page, wifi_page, wifi_log):
    c = db(wifi_log)
    # the robot (not 0, which the page selects first) with the most frames collided and receptions lost
    robot, = c.execute("SELECT robot FROM channel_cycles WHERE robot > 0 GROUP BY robot "
                       "ORDER BY sum(frames_collided) + sum(rx_lost_to_traffic) DESC, robot LIMIT 1").fetchone()
    cycle, = c.execute("SELECT cycle FROM channel_cycles WHERE robot = ? AND frames_collided > 0 AND rx_lost_to_traffic > 0 "
                       "ORDER BY cycle LIMIT 1", (robot,)).fetchone()
    want = sql_robot_channel(c, robot)
    assert sum(want["frames_collided"]) and sum(want["lost"]["preamble_missed"]) and sum(want["lost"]["half_duplex"]), \
        "the check needs losses to the traffic"
    b = page(wifi_page)
    assert b.execute_script("return window.replay.current().selected") == 0
    b.execute_script("window.replay.seekCycle(arguments[0])", cycle)
    pick = b.find_element(By.ID, "robot-pick")  # typed in, as a user does
    pick.clear()
    pick.send_keys(str(robot), "\n")
    b.execute_script("document.getElementById('robot-pick').dispatchEvent(new Event('change'))")
    assert b.execute_script("return window.replay.current().selected") == robot
    assert b.find_element(By.ID, "robot-channel").is_displayed()
    # the series, per cycle, are the log's (the busy fraction as float32)
    got = b.execute_script("return window.replay.robotChannel(arguments[0])", robot)
    assert got["cycles"] == want["cycles"] and len(want["cycles"]) == 20
    for k in ("frames_sent", "frames_collided", "rx_lost_to_traffic"):
        assert got[k] == want[k], k
    assert got["busy_fraction"] == pytest.approx(want["busy_fraction"], rel=1e-6)
    assert got["lost"] == want["lost"]
    assert got["busy_fraction"] != b.execute_script("return window.replay.robotChannel(0)")["busy_fraction"]
    # and they are what the three plots drew, with the cursor at t
    t = b.execute_script("return window.replay.current().t")
    t_cycles = b.execute_script("return window.replay.cycleTimes()")
    plots = {k: b.execute_script("return window.replay.plotted(arguments[0])", k)
             for k in ("ch-busy-plot", "ch-frames-plot", "ch-lost-plot")}
    for p in plots.values():
        assert p["t_cursor"] == t and all(s["t"] == t_cycles for s in p["series"])
    busy = plots["ch-busy-plot"]["series"]
    assert busy[0]["y"] == got["busy_fraction"] and busy[0]["label"] == f"robot {robot}"
    assert busy[1]["y"] == pytest.approx([r[0] for r in c.execute(
        "SELECT avg(busy_fraction) FROM channel_cycles GROUP BY cycle ORDER BY cycle")][:len(t_cycles)], rel=1e-6)
    assert [s["y"] for s in plots["ch-frames-plot"]["series"]] == [want["frames_sent"], want["frames_collided"]]
    lost = plots["ch-lost-plot"]["series"]
    assert [s["label"] for s in lost] == ["collision", "preamble missed", "half duplex"]
    assert [s["y"] for s in lost] == [want["lost"][f] for f in TRAFFIC_FATES]
    assert plots["ch-frames-plot"]["lo"] == 0 and plots["ch-frames-plot"]["hi"] == max(want["frames_sent"])
    # drawn: the robot's line in its colour on the busy and frames plots
    colour = _rgb(b.execute_script("return window.replay.robotColor(arguments[0])", robot))
    assert canvas_pixels(b, "ch-busy-plot", colour) > 30 and canvas_pixels(b, "ch-frames-plot", colour) > 30
    # the line of the current cycle, and the panel's data
    k = want["cycles"].index(cycle)
    now = b.find_element(By.ID, "ch-now").text
    assert (f"{want['frames_sent'][k]} frames sent, {want['frames_collided'][k]} collided" in now
            and f"preamble missed {want['lost']['preamble_missed'][k]}" in now
            and f"the robot counted {want['rx_lost_to_traffic'][k]} lost to the traffic" in now), now
    p = b.execute_script("return window.replay.panel()")
    assert p["channel"]["frames_collided"] == want["frames_collided"][k] and p["channel"]["lost"] == {
        f: want["lost"][f][k] for f in TRAFFIC_FATES}
    # seeking moves the cursor and the line, not the series
    st = b.execute_script("return window.replay.seekCycle(arguments[0])", want["cycles"][-1])
    assert b.execute_script("return window.replay.plotted('ch-lost-plot')")["t_cursor"] == st["t"]
    assert f"{want['frames_sent'][-1]} frames sent" in b.find_element(By.ID, "ch-now").text


def test_a_states_channel_log_plots_the_robots_losses_from_the_message_counts(page, work):
    states = work / "wifi-states-panel.sqlite"
    r = subprocess.run([DMPCSIM, "run", str(ROOT / "scenarios" / "paper_wifi.textproto"), "--set", "duration_s=2",
                        "--quiet", "--db", str(states), "--db-level", "states"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = work / "wifi-states-panel.html"
    replay.write_replay(replay.open_log(states), out)
    b = page(out)
    assert b.execute_script("return window.replay.meta.mode") == "aggregated"
    c = db(states)
    for robot in (0, 5):
        b.execute_script("window.replay.select(arguments[0])", robot)
        got = b.execute_script("return window.replay.robotChannel(arguments[0])", robot)
        want = sql_robot_channel(c, robot, counts="message_counts")
        assert got["lost"] == want["lost"] and got["frames_sent"] == want["frames_sent"]
        assert b.execute_script("return window.replay.plotted('ch-lost-plot')")["series"][0]["y"] == want["lost"]["collision"]


def test_the_ideal_channels_robot_panel_has_no_channel_plots(page, loss_log, work):
    out = work / "ideal-panel.html"
    replay.write_replay(replay.open_log(loss_log), out)  # this tree's viewer
    b = page(out)
    b.execute_script("window.replay.seek(2.0)")
    p = b.execute_script("return window.replay.select(3)")
    assert "channel" not in p and b.execute_script("return window.replay.robotChannel === undefined")
    assert not b.find_elements(By.ID, "robot-channel") and not b.find_elements(By.CSS_SELECTOR, "canvas[id^='ch-']")
    assert b.execute_script("return window.replay.plotted('ch-busy-plot')") is None
    assert b.execute_script("return window.replay.plotted('theta-plot')") is not None, "the panel's other plots are drawn"
    assert "Channel" not in b.find_element(By.ID, "robot-box").text


def test_the_page_of_a_log_is_the_same_bytes_every_time(wifi_log, work):
    pages = []
    for k in range(2):
        out = work / f"wifi-again-{k}.html"
        replay.write_replay(replay.open_log(wifi_log), out)
        pages.append(out.read_bytes())
    assert pages[0] == pages[1] and b"robot_busy" in pages[0]


def test_a_strided_page_plots_the_robots_channel_per_block_and_says_so(page, wifi_log, work):
    db_ = replay.open_log(wifi_log)
    agg = replay.replay_data(db_, "aggregated")
    per_cycle = len(json.dumps(agg)) - len(json.dumps(agg["channel"].pop("frames")))  # the mode is chosen without them
    out = work / "wifi-strided.html"
    replay.write_replay(db_, out, "auto", budget_bytes=int((replay.TEMPLATE_BYTES + per_cycle) / (1 - replay.FRAME_FLOOR)) - 100)
    b = page(out)
    k = b.execute_script("return window.replay.meta.cycle_stride")
    assert k > 1
    robot = 4
    b.execute_script("window.replay.select(arguments[0])", robot)
    assert f"per block of {k} MPC cycles" in b.find_element(By.ID, "robot-channel").text
    want = sql_robot_channel(db(wifi_log), robot)
    got = b.execute_script("return window.replay.robotChannel(arguments[0])", robot)
    blocks = range(0, len(want["cycles"]), k)
    assert got["cycles"] == want["cycles"][::k]
    for name in ("frames_sent", "frames_collided", "rx_lost_to_traffic"):
        assert got[name] == [sum(want[name][q:q + k]) for q in blocks], name
    assert got["lost"] == {f: [sum(want["lost"][f][q:q + k]) for q in blocks] for f in TRAFFIC_FATES}
    assert got["busy_fraction"] == pytest.approx([sum(want["busy_fraction"][q:q + k]) / len(want["busy_fraction"][q:q + k])
                                                  for q in blocks], abs=1e-4)  # quantized to 16 bits
