"""The per-robot views of the event log (eventlog/schema.sql, docs/EVENTLOG.md "Per-robot
views") against an independent computation from the raw tables: the broadcasts'
decisions decoded here from their JSON, arrivals, records, admm and states."""
import json
import math
import os
import pathlib
import sqlite3
import subprocess
from collections import Counter, defaultdict

import pytest

ROOT = pathlib.Path(os.environ.get("DMPC_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
DMPCSIM = os.environ.get("DMPCSIM", str(ROOT / "build" / "app" / "dmpcsim"))
DT_NS = 100_000_000  # paper_loss10's timing.dt_s = 0.1


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    path = tmp_path_factory.mktemp("robot-views") / "run.sqlite"
    r = subprocess.run([DMPCSIM, "run", str(ROOT / "scenarios" / "paper_loss10.textproto"), "--set", "duration_s=8",
                        "--quiet", "--db", str(path)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return sqlite3.connect(f"file:{path}?mode=ro", uri=True)


def raw_counts(db):
    """{(robot, cycle): Counter of (kind name, 'expected' | 'received')} from the raw tables."""
    kinds = dict(db.execute("SELECT kind, name FROM message_kinds"))
    fates = dict(db.execute("SELECT fate, name FROM fates"))
    tx = {}
    out = defaultdict(Counter)

    def count(dst, seq, fate):
        kind, cycle = tx[seq]
        if fates[fate] != "out_of_range":
            out[(dst, cycle)][(kinds[kind], "expected")] += 1
        if fates[fate] == "delivered":
            out[(dst, cycle)][(kinds[kind], "received")] += 1

    for seq, kind, cycle, decisions in db.execute("SELECT event_seq, kind, cycle, decisions FROM broadcasts"):
        tx[seq] = (kind, cycle)
        for dst, fate in json.loads(decisions) if decisions else []:
            count(dst, seq, fate)
    for seq, dst, fate in db.execute("SELECT tx_seq, dst, fate FROM arrivals"):
        count(dst, seq, fate)
    assert db.execute("SELECT count(*) FROM records WHERE kind = 'msg.rx'").fetchone()[0] == 0, \
        "every decision is in broadcasts or arrivals in this run"
    return out


def test_robot_cycles_count_what_each_robot_expected_and_received_as_the_raw_tables_say(log):
    raw = raw_counts(log)
    iters = Counter((r, c) for r, c in log.execute("SELECT robot, cycle FROM admm"))
    stale = Counter((r, c) for r, c in log.execute("SELECT robot, a FROM records WHERE kind = 'msg.stale'"))
    applied = {(r, c): (t, n) for r, c, t, n in log.execute("SELECT robot, a, t_ns, b FROM records WHERE kind = 'theta.apply'")}
    begins = {(r, c): n for r, c, n in log.execute("SELECT robot, a, b FROM records WHERE kind = 'cycle.begin'")}
    rows = log.execute("SELECT robot, cycle, neighbours, beacons_expected, beacons_received, updates_expected, updates_received, "
                       "z_expected, z_received, messages_lost, stale_received, admm_iterations, hit_deadline "
                       "FROM robot_cycles").fetchall()
    assert len(rows) == len(begins)
    assert len(rows) > 300
    lost_somewhere = 0
    for robot, cycle, nb, be, br, ue, ur, ze, zr, lost, st, it, hit in rows:
        c = raw[(robot, cycle)]
        assert nb == begins[(robot, cycle)]
        assert (be, br) == (c[("beacon", "expected")], c[("beacon", "received")]), (robot, cycle)
        assert (ue, ur) == (c[("update", "expected")], c[("update", "received")]), (robot, cycle)
        assert (ze, zr) == (c[("consensus", "expected")], c[("consensus", "received")]), (robot, cycle)
        assert lost == (be - br) + (ue - ur) + (ze - zr)
        assert st == stale[(robot, cycle)]
        assert it == iters[(robot, cycle)] == applied[(robot, cycle)][1], "admm.iter rows = theta.apply's count"
        assert hit == (applied[(robot, cycle)][0] >= (cycle + 1) * DT_NS)
        lost_somewhere += lost > 0
    assert lost_somewhere > 10, "10% loss: many cycles lose something"
    # The loss-free part of a cycle: a received message was expected.
    assert all(r[4] <= r[3] and r[6] <= r[5] and r[8] <= r[7] for r in rows)


def test_robot_convergence_is_each_robots_phi_criterion_over_the_period_samples(log):
    phi = defaultdict(dict)
    for robot, t_ns, p in log.execute("SELECT robot, t_ns, phi FROM states ORDER BY event_seq"):
        if t_ns % DT_NS == 0:
            phi[robot][t_ns] = p  # the period sample (a later sample at the same instant wins)
    got = dict(log.execute("SELECT robot, convergence_time_s FROM robot_convergence"))
    assert sorted(got) == sorted(phi) == list(range(8))
    for robot, series in phi.items():
        ts = sorted(series)
        bad = [t for t in ts if abs(series[t]) >= 0.05]
        if bad and bad[-1] == ts[-1]:
            want = None
        else:
            want = 0.0 if not bad else (bad[-1] + DT_NS) * 1e-9
        assert (got[robot] is None and want is None) or got[robot] == pytest.approx(want, abs=1e-9), robot
    team = json.loads(log.execute("SELECT summary_json FROM run").fetchone()[0]).get("convergence_time_s")
    if team is not None and all(v is not None for v in got.values()):
        assert team == pytest.approx(max(got.values()), abs=1e-12)


def test_the_docs_query_runs_and_names_the_robot_that_lost_the_most_updates(log):
    doc = (ROOT / "docs" / "EVENTLOG.md").read_text()
    start = doc.index("-- which robot lost the most updates")
    sql = doc[start:doc.index("```", start)]
    rows = log.execute(sql).fetchall()
    assert len(rows) == 8
    lost = Counter()
    for (robot, _), c in raw_counts(log).items():
        lost[robot] += c[("update", "expected")] - c[("update", "received")]
    assert rows[0][0] == max(lost, key=lambda r: (lost[r], -r))
    assert [r[1] for r in rows] == sorted(lost.values(), reverse=True)


# ---- Why each cycle's iterations ended (cycle.end, robot_cycles.end_reason / overrun) ----

def _run(tmp_path_factory, name, overrides):
    path = tmp_path_factory.mktemp(name) / "run.sqlite"
    summary = path.with_suffix(".json")
    args = [DMPCSIM, "run", str(ROOT / "scenarios" / "paper.textproto"), "--set", "duration_s=3", "--quiet",
            "--db", str(path), "--summary", str(summary)]
    for o in overrides:
        args += ["--set", o]
    r = subprocess.run(args, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return sqlite3.connect(f"file:{path}?mode=ro", uri=True), json.loads(summary.read_text())


def expected_end_reasons(db, n_max, compute_s, update_window_s):
    """{(robot, cycle): reason} from the raw tables alone (records cycle.begin, admm), the
    timing given: n_max if n_max iterations completed; otherwise the next solve, begun at
    the last iteration's end (or at cycle.begin), ran past the cycle's end if
    t_last + compute >= t_end; else the last iteration ended at or after t_end, and its
    update wait (begun at the iteration before's end + compute) was the one to reach t_end
    if it could (nothing arrives within a window shorter than the latency, so every wait
    runs its full window)."""
    begins = {(r, c): t for r, c, t in db.execute("SELECT robot, a, t_ns FROM records WHERE kind = 'cycle.begin'")}
    iters = defaultdict(list)
    for r, c, t in db.execute("SELECT robot, cycle, t_ns FROM admm ORDER BY t_ns"):
        iters[(r, c)].append(t)
    compute, window = round(compute_s * 1e9), round(update_window_s * 1e9)
    out = {}
    for (r, c), t_begin in begins.items():
        ts = [t_begin] + iters[(r, c)]
        t_end = (c + 1) * DT_NS
        if len(ts) - 1 >= n_max:
            out[(r, c)] = "n_max"
        elif compute and ts[-1] + compute >= t_end:
            out[(r, c)] = "solve_overrun"
        elif len(ts) == 1:
            out[(r, c)] = "window_exhausted_beacon"
        else:
            assert ts[-1] >= t_end, (r, c, ts)
            out[(r, c)] = "window_exhausted_update" if ts[-2] + compute + window >= t_end else "window_exhausted_z"
    return out


def check_end_reasons(db, summary, want):
    rows = db.execute("SELECT robot, cycle, end_reason, overrun, admm_iterations FROM robot_cycles").fetchall()
    assert len(rows) == len(want)
    for robot, cycle, reason, overrun, _ in rows:
        assert reason == want[(robot, cycle)], (robot, cycle)
        assert overrun == (reason == "solve_overrun")
    ends = {(r, c): (n, t) for r, c, n, t in db.execute("SELECT robot, a, b, t_ns FROM records WHERE kind = 'cycle.end'")}
    applied = {(r, c): t for r, c, t in db.execute("SELECT robot, a, t_ns FROM records WHERE kind = 'theta.apply'")}
    for robot, cycle, _, _, iterations in rows:
        assert ends[(robot, cycle)] == (iterations, applied[(robot, cycle)]), "cycle.end comes with theta.apply"
    # The summary's counts, per robot and for the team, are the view's.
    by_robot = defaultdict(Counter)
    for robot, _, reason, _, _ in rows:
        by_robot[robot]["window_exhausted" if reason.startswith("window_exhausted") else reason] += 1
    for p in summary["per_robot"]:
        assert {k: int(v) for k, v in p["cycle_ends"].items() if int(v)} == dict(by_robot[p["robot"]])
    team = sum(by_robot.values(), Counter())
    assert {k: int(v) for k, v in summary["cycle_ends"].items() if int(v)} == dict(team)
    return Counter(r[2] for r in rows)


def test_on_the_ideal_network_every_cycle_ends_at_n_max(tmp_path_factory):
    db, summary = _run(tmp_path_factory, "ends-ideal", [])
    want = expected_end_reasons(db, 5, 0, 0)
    assert check_end_reasons(db, summary, want) == Counter({"n_max": 8 * 30})


def test_a_compute_delay_that_overruns_the_cycle_ends_it_by_solve_overrun(tmp_path_factory):
    # 25 ms per solve, dt = 100 ms: three iterations, and the fourth solve ends at t_end.
    db, summary = _run(tmp_path_factory, "ends-overrun", ["timing.compute_time=fixed", "timing.compute_fixed_s=0.025"])
    want = expected_end_reasons(db, 5, 0.025, 0)
    got = check_end_reasons(db, summary, want)
    assert got == Counter({"solve_overrun": 8 * 30})
    assert db.execute("SELECT min(admm_iterations), max(admm_iterations), min(overrun) FROM robot_cycles").fetchone() == (3, 3, 1)
    doc = (ROOT / "docs" / "EVENTLOG.md").read_text()
    start = doc.index("-- which robots' solves overran")
    assert db.execute(doc[start:doc.index("```", start)]).fetchall() == [(r, 30, 30) for r in range(8)]


@pytest.mark.parametrize("z_window, reason", [("0.015", "window_exhausted_update"), ("0.01", "window_exhausted_z")])
def test_a_latency_longer_than_the_windows_exhausts_them(tmp_path_factory, z_window, reason):
    # 20 ms latency; beacons are heard within their 40 ms window, updates and z never
    # within theirs (10 ms, and 15 or 10 ms): the waits run out, the last one at t_end.
    db, summary = _run(tmp_path_factory, "ends-window", ["network.latency.base_s=0.02", "timing.beacon_window_s=0.04",
                                                          "timing.update_window_s=0.01", f"timing.z_window_s={z_window}"])
    want = expected_end_reasons(db, 5, 0, 0.01)
    got = check_end_reasons(db, summary, want)
    assert got[reason] > 200, got
    assert set(got) <= {reason, "n_max"}, got  # n_max: a robot without neighbours in its first cycle
    assert db.execute("SELECT sum(overrun) FROM robot_cycles").fetchone()[0] == 0


# ---- Losses are counted only for neighbours (messages.lost; the medium decides range first) ----

# The medium decides at send time. The live transport decides at the receiver when it
# reads the datagram: with the sender's position as sent (the datagram carries it) and the
# receiver's position at that moment. So each decision is checked against the sender where
# it stood at the broadcast and the receiver where it stood at the decision, both from the
# plant samples in `states` (for the medium both are the send time).
@pytest.mark.parametrize("command, scenario, fate", [("run", "paper_crash", "node_down"),
                                                     ("run", "paper_linkfail", "link_down"),
                                                     ("live", "paper_crash", "node_down")])
def test_a_crash_or_a_cut_loses_messages_only_to_receivers_within_range_at_send_time(tmp_path_factory, command, scenario,
                                                                                       fate):
    path = tmp_path_factory.mktemp(scenario) / "run.sqlite"
    summary = path.with_suffix(".json")
    extra = ["--time-scale", "10"] if command == "live" else []
    r = subprocess.run([DMPCSIM, command, str(ROOT / "scenarios" / f"{scenario}.textproto"), "--set", "duration_s=22",
                        "--quiet", "--db", str(path), "--summary", str(summary)] + extra, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    fates = dict(db.execute("SELECT fate, name FROM fates"))
    rows = list(db.execute("SELECT event_seq, tx_seq, dst, fate FROM receptions"))
    src = dict(db.execute("SELECT event_seq, src FROM broadcasts"))
    # Where every robot stood at each broadcast and each decision: the latest plant sample
    # before it (the transport moves a robot at each sample).
    wanted = set(src) | {seq for seq, *_ in rows}
    events = sorted([(s, 0, (r, x, y)) for s, r, x, y in db.execute("SELECT event_seq, robot, x_m, y_m FROM states")] +
                    [(s, 1, None) for s in wanted])
    where, at = {}, {}
    for seq, kind, v in events:
        if kind == 0:
            where[v[0]] = (v[1], v[2])
        else:
            at[seq] = dict(where)
    decisions = [(tx, dst, fates[f], math.dist(at[tx][src[tx]], at[seq if command == "live" else tx][dst]))
                 for seq, tx, dst, f in rows]
    lost = [d for _, _, f, d in decisions if f not in ("delivered", "out_of_range")]
    assert sum(1 for _, _, f, _ in decisions if f == fate) > 100
    assert all(d <= 1.0 for d in lost), "a loss is a message a neighbour was sent"
    assert all(d > 1.0 for _, _, f, d in decisions if f == "out_of_range")
    s = json.loads(summary.read_text())
    assert int(s["messages"]["lost"]) == len(lost)
    assert int(s["messages"]["dropped"][fate]) == sum(1 for _, _, f, _ in decisions if f == fate)


def test_a_robot_that_crashes_during_its_iterations_ends_that_cycle_crashed_without_theta(tmp_path_factory):
    # Robot 3 crashes at 15.045 s, in cycle 150's first update wait (15.04 .. 15.05 s).
    path = tmp_path_factory.mktemp("ends-crash") / "run.sqlite"
    summary = path.with_suffix(".json")
    r = subprocess.run([DMPCSIM, "run", str(ROOT / "scenarios" / "paper_crash.textproto"), "--quiet", "--db", str(path),
                        "--summary", str(summary), "--set", "duration_s=16", "--set", "faults[0].t_s=15.045",
                        "--set", "network.latency.base_s=0.02", "--set", "timing.beacon_window_s=0.04",
                        "--set", "timing.update_window_s=0.01", "--set", "timing.z_window_s=0.015"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    crashed = db.execute("SELECT robot, cycle, end_reason, overrun, hit_deadline, admm_iterations FROM robot_cycles "
                         "WHERE end_reason = 'crashed'").fetchall()
    assert crashed == [(3, 150, "crashed", 0, None, 0)]
    assert db.execute("SELECT t_ns FROM records WHERE kind = 'cycle.end' AND robot = 3 AND a = 150").fetchone() == (15_050_000_000,), \
        "recorded when its pending wait ends"
    assert db.execute("SELECT count(*) FROM records WHERE kind = 'theta.apply' AND robot = 3 AND a = 150").fetchone() == (0,)
    assert db.execute("SELECT max(cycle) FROM robot_cycles WHERE robot = 3").fetchone() == (150,)
    s = json.loads(summary.read_text())
    assert int(s["cycle_ends"]["crashed"]) == 1 and int(s["per_robot"][3]["cycle_ends"]["crashed"]) == 1
