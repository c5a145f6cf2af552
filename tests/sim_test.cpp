// End-to-end tests of the networked simulator: equivalence with the ideal team loop,
// determinism, scenario files and their errors.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>

#include "dmpc/agents/metrics.hpp"
#include "dmpc/run/runner.hpp"
#include "dmpc/core/trace.hpp"

using namespace dmpc;
using namespace dmpc::study;

namespace {
std::string scenario_path(const std::string& name) { return std::string(DMPC_SOURCE_DIR) + "/scenarios/" + name; }

RunConfig short_paper(double seconds, std::vector<Override> extra = {}) {
  extra.insert(extra.begin(), Override{"duration_s", std::to_string(seconds)});
  return load_scenario(scenario_path("paper.textproto"), extra);
}
}  // namespace

TEST(IdealNetwork, NetworkedRunReproducesTheIdealTeamLoopWithin1e9) {
  // Zero latency, no loss, zero compute time, zero windows: every message of a phase is
  // delivered within the instant, so the networked robots must compute exactly what the
  // synchronous ideal loop computes. Expectation: every robot's position at every step
  // differs by at most 1e-9 m over the whole 60 s paper scenario.
  const RunConfig rc = load_scenario(scenario_path("paper.textproto"));
  const RunResult net = run_scenario(rc);
  auto curve = agents::CurveRegistry::instance().make(rc.curve_name, rc.curve_params);
  agents::IdealTeam ideal(*curve, team_config(rc));
  ideal.run();
  ASSERT_EQ(net.states.size(), ideal.states().size());
  double worst = 0;
  for (std::size_t k = 0; k < net.states.size(); ++k) {
    ASSERT_EQ(net.states[k].robot, ideal.states()[k].robot);
    ASSERT_NEAR(net.states[k].t, ideal.states()[k].t, 1e-12);
    worst = std::max(worst, (net.states[k].x - ideal.states()[k].x).norm());
  }
  EXPECT_LE(worst, 1e-9);
  EXPECT_EQ(net.messages.fate[static_cast<int>(netsim::Fate::random_loss)], 0u);
  EXPECT_EQ(net.solve_failures, 0u);
}

TEST(IdealNetwork, PaperScenarioMeetsThePaperClaims) {
  // eta = (1, 5, 5): safe (min distance >= 2r = 0.6 m), converged (max|phi| < 0.01 at
  // the end), circulating in one direction.
  const RunResult r = run_scenario(load_scenario(scenario_path("paper.textproto")));
  EXPECT_GE(r.metrics.min_distance, 0.6);
  EXPECT_EQ(r.metrics.collisions, 0);
  EXPECT_LT(r.metrics.final_max_abs_phi, 0.01);
  for (double w : r.metrics.angular_speed) EXPECT_GT(w, 0);
}

TEST(Determinism, SameSeedGivesTheSameFingerprintAndAnotherSeedWithLossADifferentOne) {
  const std::vector<Override> loss{{"network.loss.model", "\"bernoulli\""}, {"network.loss.p", "0.1"}};
  RunConfig a = short_paper(5, loss), b = short_paper(5, loss);
  const RunResult ra = run_scenario(a), rb = run_scenario(b);
  EXPECT_EQ(ra.fingerprint, rb.fingerprint);
  EXPECT_EQ(ra.events, rb.events);
  ASSERT_EQ(ra.states.size(), rb.states.size());
  for (std::size_t k = 0; k < ra.states.size(); ++k) ASSERT_EQ(ra.states[k].x, rb.states[k].x);
  std::uint64_t seed = 2;
  RunConfig c = load_scenario(scenario_path("paper.textproto"), {{"duration_s", "5"}, loss[0], loss[1]}, &seed);
  EXPECT_NE(run_scenario(c).fingerprint, ra.fingerprint);
  // Without randomness in the model the seed decides nothing.
  std::uint64_t s3 = 3;
  EXPECT_EQ(run_scenario(load_scenario(scenario_path("paper.textproto"), {{"duration_s", "5"}}, &s3)).fingerprint,
            run_scenario(short_paper(5)).fingerprint);
}

TEST(Determinism, ARunThatKeepsNoStatesHasTheSameMetricsFingerprintAndExtent) {
  // dmpcsim run does not keep RunResult::states (RunOptions::keep_states): the metrics
  // come from each robot's states and the field grid from the extent. Both must be those
  // of a run that keeps them (paper_crash: a robot crashes at 15 s).
  const RunConfig rc = load_scenario(scenario_path("paper_crash.textproto"), {{"duration_s", "20"}});
  const RunResult kept = run_scenario(rc);
  RunOptions o;
  o.keep_states = false;
  const RunResult lean = run_scenario(rc, o);
  EXPECT_TRUE(lean.states.empty());
  ASSERT_FALSE(kept.states.empty());
  EXPECT_EQ(lean.fingerprint, kept.fingerprint);
  EXPECT_EQ(lean.metrics.min_distance, kept.metrics.min_distance);
  EXPECT_EQ(lean.metrics.collisions, kept.metrics.collisions);
  EXPECT_EQ(lean.metrics.convergence_time, kept.metrics.convergence_time);
  EXPECT_EQ(lean.metrics.robot_convergence_time, kept.metrics.robot_convergence_time);
  EXPECT_EQ(lean.metrics.angular_speed, kept.metrics.angular_speed);
  EXPECT_EQ(lean.metrics.final_max_abs_phi, kept.metrics.final_max_abs_phi);
  // The metrics are those of the interleaved states' definition, every field.
  const agents::RunMetrics m = agents::compute_metrics(kept.states, kept.robots, rc.robot_radius);
  EXPECT_EQ(lean.metrics.min_distance, m.min_distance);
  EXPECT_EQ(lean.metrics.collisions, m.collisions);
  EXPECT_EQ(lean.metrics.first_collision_t, m.first_collision_t);
  EXPECT_EQ(lean.metrics.final_max_abs_phi, m.final_max_abs_phi);
  EXPECT_EQ(lean.metrics.convergence_time, m.convergence_time);
  EXPECT_EQ(lean.metrics.robot_convergence_time, m.robot_convergence_time);
  EXPECT_EQ(lean.metrics.angular_speed, m.angular_speed);
  EXPECT_EQ(m.robot_convergence_time.size(), 8u);
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (const auto& st : kept.states) {
    x0 = std::min(x0, st.x.x()), x1 = std::max(x1, st.x.x());
    y0 = std::min(y0, st.x.y()), y1 = std::max(y1, st.x.y());
  }
  EXPECT_EQ(lean.extent.x0, x0);
  EXPECT_EQ(lean.extent.x1, x1);
  EXPECT_EQ(lean.extent.y0, y0);
  EXPECT_EQ(lean.extent.y1, y1);
}

TEST(Faults, ARobotRestartedWithinTheCycleOfItsCrashSitsOutThatCycleAndJoinsTheNext) {
  // Robot 3 crashes at 1.005 s and restarts at 1.010 s, while its first solve of cycle 10
  // (at 1.0 s) is still "computing" (compute_time fixed, 15 ms). The restarted robot has
  // a fresh controller with no neighbours set up: it must not carry on with cycle 10 (it
  // once solved an empty problem there and the run crashed), but end it as crashed and
  // run every later cycle to n_max, as the others do. The same at 2 threads.
  std::string text = read_text_file(scenario_path("paper_crash.textproto"), "paper_crash");
  text.replace(text.find("duration_s: 60"), 14, "duration_s: 2");
  text.replace(text.find("timing { dt_s: 0.1 }"), 20, R"(timing { dt_s: 0.1 compute_time: "fixed" compute_fixed_s: 0.015 })");
  text.replace(text.find("faults {"), std::string::npos,
               "faults { t_s: 1.005 kind: \"node_crash\" a: 3 }\nfaults { t_s: 1.01 kind: \"node_restart\" a: 3 }\n");
  const RunConfig rc = load_scenario_text(text, "crash_restart");
  std::string fingerprint;
  for (const unsigned threads : {1u, 2u}) {
    MemorySink trace;
    RunOptions o;
    o.extra_sink = &trace;
    o.threads = threads;
    const RunResult r = run_scenario(rc, o);
    std::map<std::int64_t, std::string> ends;  // robot 3's cycle.end reasons by cycle
    for (const auto& x : trace.records())
      if (x.kind == "cycle.end" && x.node == 3) ends[x.a] = x.cause;
    ASSERT_EQ(ends.size(), 20u) << threads;
    for (const auto& [c, reason] : ends) EXPECT_EQ(reason, c == 10 ? "crashed" : "n_max") << "cycle " << c;
    EXPECT_EQ(trace.count("robot.restart"), 1u);
    EXPECT_EQ(r.cycle_ends.crashed, 1u);
    if (threads == 1) fingerprint = r.fingerprint;
    else EXPECT_EQ(r.fingerprint, fingerprint);
  }
}

TEST(Faults, TheSummarysAdmmMeansCountTheIterationsACrashedCycleCompleted) {
  // Robot 3 crashes at 1.035 s, after two 15-ms solves of cycle 10: that cycle began and
  // completed two iterations (the log's admm rows and robot_cycles count them), but the
  // summary's means left out every cycle that applied no theta.
  std::string text = read_text_file(scenario_path("paper_crash.textproto"), "paper_crash");
  text.replace(text.find("duration_s: 60"), 14, "duration_s: 2");
  text.replace(text.find("timing { dt_s: 0.1 }"), 20, R"(timing { dt_s: 0.1 compute_time: "fixed" compute_fixed_s: 0.015 })");
  text.replace(text.find("faults {"), std::string::npos, "faults { t_s: 1.035 kind: \"node_crash\" a: 3 }\n");
  MemorySink trace;
  RunOptions o;
  o.extra_sink = &trace;
  const RunResult r = run_scenario(load_scenario_text(text, "crash_mid_cycle"), o);
  std::size_t cycles = 0, iterations = 0;
  std::map<std::pair<std::int64_t, std::int64_t>, double> last_primal;  // (robot, cycle): after its last iteration
  int crashed_iterations = -1;
  for (const auto& x : trace.records()) {
    if (x.kind == "cycle.begin") ++cycles;
    if (x.kind == "admm.iter") {
      ++iterations;
      last_primal[{x.node, x.a}] = x.v[0];
    }
    if (x.kind == "cycle.end" && x.cause == "crashed") crashed_iterations = static_cast<int>(x.b);
  }
  ASSERT_EQ(crashed_iterations, 2) << "the crash falls after two iterations of its cycle";
  EXPECT_EQ(r.iterations_mean, static_cast<double>(iterations) / static_cast<double>(cycles));
  double sum = 0;
  for (const auto& [k, v] : last_primal) sum += v;
  EXPECT_NEAR(r.primal.mean, sum / static_cast<double>(last_primal.size()), 1e-12 * std::abs(r.primal.mean));
}

TEST(Scenarios, EveryShippedScenarioLoads) {
  for (const char* f : {"paper.textproto", "paper_eta3_1.textproto", "paper_eta3_10.textproto", "paper_loss10.textproto",
                        "paper_burst.textproto", "paper_latency.textproto", "paper_linkfail.textproto",
                        "paper_crash.textproto"})
    EXPECT_NO_THROW(load_scenario(scenario_path(f))) << f;
}

namespace {
std::string error_of(const std::string& text, std::vector<Override> o = {}) {
  try {
    load_scenario_text(text, "bad.textproto", o);
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(ScenarioErrors, SyntaxErrorsNameFileLineAndColumn) {
  EXPECT_EQ(error_of("name: \"x\"\nrobots { count: 3 \n  radius_m: }\n").rfind("bad.textproto:3:", 0), 0u)
      << error_of("name: \"x\"\nrobots { count: 3 \n  radius_m: }\n");
  // protobuf's tokenizer reports an unknown field at the ':' after its name (column 17
  // here; the name spans columns 11-16). We check the line and that the column falls on
  // the offending token, not protobuf's exact choice.
  const std::string e = error_of("name: \"x\"\n\nnetwork { rang_m: 1 }\n");
  ASSERT_EQ(e.rfind("bad.textproto:3:", 0), 0u) << e;
  const int col = std::stoi(e.substr(std::string("bad.textproto:3:").size()));
  EXPECT_GE(col, 11) << e;
  EXPECT_LE(col, 17) << e;
  EXPECT_NE(e.find("rang_m"), std::string::npos) << e;
}

TEST(ScenarioErrors, InvalidValuesNameFileLineColumnAndField) {
  const std::string base = "robots { count: 2 line_from { x: 3 } line_step { y: 1 } }\n";
  std::string e = error_of(base + "network {\n  range_m: 1\n  loss { model: \"bernoulli\" p: 1.5 }\n}\n");
  EXPECT_EQ(e.rfind("bad.textproto:4:29: network.loss.p: must be <= 1", 0), 0u) << e;
  e = error_of(base + "admm { n_max: 0 }\n");
  EXPECT_EQ(e.rfind("bad.textproto:2:8: admm.n_max: must be >= 1", 0), 0u) << e;
  e = error_of(base + "faults { t_s: 1 kind: \"node_crash\" a: 7 }\n");
  EXPECT_EQ(e.rfind("bad.textproto:2:36: faults[0].a: robot 7 does not exist", 0), 0u) << e;
  e = error_of(base + "curve { name: \"spiral\" }\n");
  EXPECT_EQ(e.rfind("bad.textproto:2:9: curve.name: unknown curve 'spiral'", 0), 0u) << e;
  e = error_of(base + "solver { tol: -1 }\n");
  EXPECT_EQ(e.rfind("bad.textproto:2:10: solver.tol: must be > 0", 0), 0u) << e;
  e = error_of("robots { }\n");
  EXPECT_NE(e.find("robots: no robots"), std::string::npos) << e;
}

TEST(ScenarioErrors, OverridesAreAppliedAndTheirErrorsNameTheOverride) {
  const std::string base = "robots { count: 2 line_from { x: 3 } line_step { y: 1 } }\n";
  RunConfig rc = load_scenario_text(base, "ok.textproto", {{"admm.n_max", "3"}, {"curve.params.a", "0.05"},
                                                           {"network.loss", "{model: \"bernoulli\" p: 0.25}"}});
  EXPECT_EQ(rc.controller.n_max, 3);
  EXPECT_EQ(rc.curve_params.at("a"), 0.05);
  EXPECT_EQ(rc.medium.loss.p, 0.25);
  EXPECT_NE(error_of(base, {{"admm.n_max", "0"}}).find("--set admm.n_max: admm.n_max: must be >= 1"), std::string::npos);
  EXPECT_NE(error_of(base, {{"admm.nmax", "3"}}).find("has no field 'nmax'"), std::string::npos);
  EXPECT_NE(error_of(base, {{"admm.n_max", "many"}}).find("is not a valid"), std::string::npos);
  EXPECT_NE(error_of(base, {{"faults[2].t_s", "1"}}).find("index 2 is out of range"), std::string::npos);
}

TEST(Backends, IpoptRunsTheNetworkedPaperScenarioLikeNewton) {
  // The first 3 s (1200 warm-started local solves per backend). Expectation: no failed
  // solve with either backend, and positions within 1e-4 m of each other: the backends
  // agree to ~1e-7 per solve, and 30 cycles do not amplify that past 1e-4 here. (This
  // caught ReOptimizeTNLP, which made warm-started Ipopt solves fail.)
  const RunResult a = run_scenario(short_paper(3));
  const RunResult b = run_scenario(short_paper(3, {{"solver.backend", "\"ipopt\""}}));
  EXPECT_EQ(a.solve_failures, 0u);
  EXPECT_EQ(b.solve_failures, 0u);
  ASSERT_EQ(a.states.size(), b.states.size());
  double worst = 0;
  for (std::size_t k = 0; k < a.states.size(); ++k) worst = std::max(worst, (a.states[k].x - b.states[k].x).norm());
  EXPECT_LT(worst, 1e-4);
}
