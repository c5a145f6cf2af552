// Stopping on residuals (admm.eps_abs / eps_rel) and the consensus diagnostics
// (docs/ADMM.md): the rule, what it saves, that no robot waits for a stopped neighbour,
// that a tolerance of 0 is no stopping, and the warnings of a consensus unmet.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>

#include "dmpc/agents/admm.hpp"
#include "dmpc/agents/inbox.hpp"
#include "dmpc/core/trace_kinds.hpp"
#include "dmpc/run/runner.hpp"
#include "dmpc/run/summary.hpp"

using namespace dmpc;
using namespace dmpc::study;

namespace {
std::string scenario_path(const std::string& name) { return std::string(DMPC_SOURCE_DIR) + "/scenarios/" + name; }

RunConfig paper(std::vector<Override> extra = {}, const std::string& file = "paper.textproto") {
  return load_scenario(scenario_path(file), extra);
}
RunConfig short_paper(double seconds, std::vector<Override> extra = {}) {
  extra.insert(extra.begin(), Override{"duration_s", std::to_string(seconds)});
  return paper(extra);
}
const std::vector<Override> kTol{{"admm.eps_abs", "1e-3"}, {"admm.eps_rel", "1e-3"}};

std::vector<Override> with(std::vector<Override> a, const std::vector<Override>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

bool any_mentions(const std::vector<std::string>& v, const std::string& s) {
  return std::any_of(v.begin(), v.end(), [&](const std::string& w) { return w.find(s) != std::string::npos; });
}

// Records, per robot, the cycle.end records and the times of every update a robot sent.
class EndSink final : public TraceSink {
 public:
  struct End {
    std::int64_t t_ns;
    int robot;
    std::int64_t cycle, iterations;
    std::string reason;
  };
  std::vector<End> ends;
  std::map<std::pair<std::int64_t, int>, std::int64_t> neighbours;  // (cycle, robot) -> |Xi|

 private:
  void do_record(const TraceRecord& r) override {
    if (r.kind == trace::CycleEnd::kName) ends.push_back({r.t.ns(), r.node, r.a, r.b, std::string(r.cause)});
    if (r.kind == trace::CycleBegin::kName) neighbours[{r.a, r.node}] = r.b;
    if (r.kind == trace::AdmmIter::kName) residuals[{r.node, r.a, r.b}] = {r.v[0], r.v[1]};
  }

 public:
  std::map<std::tuple<int, std::int64_t, std::int64_t>, std::pair<double, double>> residuals;  // (robot, cycle, k)
};
}  // namespace

TEST(StopTolerance, IsBoydsAbsolutePlusRelativeOverTheRobotsPairs) {
  agents::PairMap pairs;
  pairs[0].theta = {3, 0};  // |theta| = 5 over both pairs
  pairs[0].z = {0, 0};
  pairs[0].y = {0, 2};
  pairs[2].theta = {0, 4};
  pairs[2].z = {1, 0};  // |z| = 1
  pairs[2].y = {0, 0};  // |y| = 2
  const agents::StopTolerance tol{.on = true, .eps_abs = 0.5, .eps_rel = 0.1};
  const agents::Residuals eps = agents::tolerances(pairs, tol);
  EXPECT_DOUBLE_EQ(eps.primal, 2 * 0.5 + 0.1 * 5);  // sqrt(p) = sqrt(4) = 2
  EXPECT_DOUBLE_EQ(eps.dual, 2 * 0.5 + 0.1 * 2);
  EXPECT_TRUE(agents::below({1.4, 1.1}, eps));
  EXPECT_FALSE(agents::below({1.5, 1.1}, eps));  // strictly below
  EXPECT_FALSE(agents::below({0, 0}, agents::Residuals{0, 0}));  // a tolerance of 0 never passes
}

TEST(InboxStops, AStoppedSenderIsNotWaitedForAfterItsLastIterationAndCountsAsConverged) {
  agents::Inbox in;
  in.set_neighbours({1, 2});
  auto update = [](int from, std::uint32_t k, bool converged) {
    agents::InboxMessage m;
    m.kind = agents::InboxMessage::Kind::update;
    m.sender = from;
    m.cycle = 0;
    m.iteration = k;
    m.flag = converged;
    return m;
  };
  auto z = [](int from, std::uint32_t k, bool last) {
    agents::InboxMessage m;
    m.kind = agents::InboxMessage::Kind::consensus;
    m.sender = from;
    m.cycle = 0;
    m.iteration = k;
    m.flag = last;
    return m;
  };
  in.absorb(update(1, 1, true));
  in.absorb(update(2, 1, false));
  EXPECT_TRUE(in.have_all_updates(0, 1));
  EXPECT_FALSE(in.all_converged(0, 1));  // robot 2 did not say so
  in.absorb(z(1, 1, true));              // robot 1 stops after iteration 1
  in.absorb(z(2, 1, false));
  EXPECT_TRUE(in.have_all_z(0, 1));
  EXPECT_FALSE(in.have_all_updates(0, 2));  // robot 2's update of 2 is missing
  in.absorb(update(2, 2, true));
  EXPECT_TRUE(in.have_all_updates(0, 2));  // robot 1 stopped: not waited for
  EXPECT_TRUE(in.all_converged(0, 2));     // and counts as converged
  EXPECT_FALSE(in.have_all_z(0, 2));
  in.absorb(z(2, 2, false));
  EXPECT_TRUE(in.have_all_z(0, 2));
  agents::Inbox fresh;  // without a stop, a silent neighbour is waited for
  fresh.set_neighbours({1, 2});
  fresh.absorb(update(2, 2, true));
  EXPECT_FALSE(fresh.have_all_updates(0, 2));
  EXPECT_FALSE(fresh.all_converged(0, 2));
}

TEST(StoppingOnResiduals, ToleranceZeroIsNoStopping) {
  const RunResult off = run_scenario(short_paper(10));
  const RunResult zero = run_scenario(short_paper(10, {{"admm.eps_abs", "0"}, {"admm.eps_rel", "0"}}));
  EXPECT_EQ(zero.fingerprint, off.fingerprint);
  EXPECT_EQ(zero.messages.bytes_sent, off.messages.bytes_sent);
  EXPECT_EQ(zero.cycle_ends.converged, 0u);
  EXPECT_TRUE(zero.stopping);
  EXPECT_FALSE(off.stopping);
}

TEST(StoppingOnResiduals, SavesExactlyTheMessagesItCountsOnTheIdealNetwork) {
  // Ideal network, zero windows: without stopping every robot-cycle sends a beacon and
  // n_max updates and z values. With stopping, the messages sent are those less the ones
  // counted as not sent.
  const RunConfig rc = short_paper(20, kTol);
  const RunResult r = run_scenario(rc);
  const std::uint64_t robot_cycles = static_cast<std::uint64_t>(r.robots) * static_cast<std::uint64_t>(rc.timing.cycles);
  const std::uint64_t full = robot_cycles * (1 + 2 * static_cast<std::uint64_t>(rc.controller.n_max));
  EXPECT_GT(r.cycle_ends.converged, 0u);
  EXPECT_GT(r.iterations_skipped, 0u);
  EXPECT_EQ(r.messages.sent, full - r.messages_not_sent());
  EXPECT_EQ(r.cycle_ends.n_max + r.cycle_ends.converged, robot_cycles);
  const summary::Summary s = to_summary(r);
  EXPECT_EQ(s.admm().messages_not_sent(), 2 * s.admm().iterations_skipped());
  EXPECT_EQ(s.admm().n_max(), 5u);
  EXPECT_EQ(s.cycle_ends().converged(), r.cycle_ends.converged);
  std::uint64_t per_robot = 0;
  for (const auto& rs : s.per_robot()) per_robot += rs.cycle_ends().converged();
  EXPECT_EQ(per_robot, r.cycle_ends.converged);
  // Still the paper's outcome: safe and converged.
  EXPECT_GE(r.metrics.min_distance, 0.6);
}

TEST(StoppingOnResiduals, NoRobotWaitsOutAWindowForAStoppedNeighbour) {
  // Windows of 40 ms in a 100 ms cycle on an ideal network: every message arrives at once,
  // so a wait ends at once unless it waits for a message that never comes (two such
  // waits reach the cycle's end). Some robot must iterate on after a neighbour stopped.
  EndSink ends;
  RunOptions opt;
  opt.extra_sink = &ends;
  const RunResult r = run_scenario(
      short_paper(20, with(kTol, {{"timing.update_window_s", "0.04"}, {"timing.z_window_s", "0.04"}})), opt);
  EXPECT_GT(r.cycle_ends.converged, 0u);
  EXPECT_EQ(r.cycle_ends.window_exhausted, 0u);
  // Every cycle's iterations end at the instant it began (t0 = cycle dt): no wait waited.
  bool mixed = false;  // a cycle in which one robot stopped and another iterated on
  std::map<std::int64_t, std::pair<std::int64_t, std::int64_t>> iters;  // cycle -> (min, max) iterations
  for (const auto& e : ends.ends) {
    EXPECT_EQ(e.t_ns, e.cycle * 100'000'000) << "robot " << e.robot << " cycle " << e.cycle << " " << e.reason;
    auto [it, fresh] = iters.try_emplace(e.cycle, e.iterations, e.iterations);
    it->second.first = std::min(it->second.first, e.iterations);
    it->second.second = std::max(it->second.second, e.iterations);
  }
  for (const auto& [c, mm] : iters) mixed |= mm.first < mm.second;
  EXPECT_TRUE(mixed);
}

TEST(StoppingOnResiduals, ARobotStopsOnlyWhenItAndEveryNeighbourMetTheTolerance) {
  // With eps_rel 0 the tolerance is sqrt(p) eps_abs, p = 2 (|Xi_j| + 1): known from the
  // records. A robot that ends converged after iteration k must have had, it and every
  // robot within range at t0 (its neighbours on the ideal network), residuals of k - 1
  // below it. A rule that looked at its own residuals alone breaks this.
  const double eps_abs = 1e-3;
  EndSink ends;
  RunOptions opt;
  opt.extra_sink = &ends;
  const RunConfig rc = short_paper(20, {{"admm.eps_abs", "1e-3"}});
  const RunResult r = run_scenario(rc, opt);
  const auto n = static_cast<std::size_t>(r.robots);
  ASSERT_EQ(r.states.size(), n * (static_cast<std::size_t>(rc.timing.cycles) + 1));
  int checked = 0, with_neighbours = 0;
  for (const auto& e : ends.ends) {
    if (e.reason != trace::cycle_end::converged) continue;
    const std::int64_t k = e.iterations - 1;
    ASSERT_GE(k, 1);
    const auto& xi = r.states[static_cast<std::size_t>(e.cycle) * n + static_cast<std::size_t>(e.robot)].x;
    int nbrs = 0;
    for (std::size_t j = 0; j < n; ++j) {
      const auto& xj = r.states[static_cast<std::size_t>(e.cycle) * n + j].x;
      if ((xj - xi).norm() > rc.medium.range.range) continue;
      nbrs += static_cast<int>(j) != e.robot;
      const double tol = std::sqrt(2.0 * static_cast<double>(ends.neighbours.at({e.cycle, static_cast<int>(j)}) + 1)) * eps_abs;
      const auto [pr, du] = ends.residuals.at({static_cast<int>(j), e.cycle, k - 1});
      EXPECT_LT(pr, tol) << "robot " << e.robot << " stopped in cycle " << e.cycle << " with robot " << j << " unconverged";
      EXPECT_LT(du, tol) << "robot " << e.robot << " stopped in cycle " << e.cycle << " with robot " << j << " unconverged";
    }
    ++checked;
    with_neighbours += nbrs > 0;
  }
  EXPECT_GT(checked, 0);
  EXPECT_GT(with_neighbours, 0);
}

TEST(StoppingOnResiduals, ThreadsGiveTheSameFingerprint) {
  const RunConfig rc = short_paper(10, with(kTol, {{"network.loss.model", "\"bernoulli\""}, {"network.loss.p", "0.1"}}));
  RunOptions two;
  two.threads = 2;
  const RunResult a = run_scenario(rc), b = run_scenario(rc, two), c = run_scenario(rc);
  EXPECT_EQ(a.fingerprint, b.fingerprint);
  EXPECT_EQ(a.fingerprint, c.fingerprint);
  EXPECT_GT(a.cycle_ends.converged, 0u);
}

TEST(StoppingOnResiduals, BadTolerancesAreRefusedNamingTheField) {
  for (const auto& [o, field] : std::vector<std::pair<Override, std::string>>{{{"admm.eps_abs", "-1"}, "admm.eps_abs"},
                                                                             {{"admm.eps_abs", "nan"}, "admm.eps_abs"},
                                                                             {{"admm.eps_rel", "1"}, "admm.eps_rel"},
                                                                             {{"admm.eps_rel", "-0.1"}, "admm.eps_rel"}}) {
    try {
      (void)paper({o});
      ADD_FAILURE() << o.path << "=" << o.value << " was accepted";
    } catch (const ScenarioError& e) {
      EXPECT_EQ(e.field(), field) << e.what();
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  }
}

// ---- Diagnostics ----

TEST(ConsensusDiagnostics, ThePaperScenarioDoesNotWarn) {
  const RunResult r = run_scenario(paper());
  EXPECT_TRUE(r.diagnostics.empty()) << r.diagnostics.front();
}

TEST(ConsensusDiagnostics, Eta3Of5000WithRho4WarnsAndNamesRho) {
  // Issue 27: 4 colliding pairs, min distance 0, final primal residual 1.85, and (then)
  // no warning.
  const RunResult r = run_scenario(paper({{"controller.eta3", "5000"}}));
  ASSERT_GT(r.metrics.collisions, 0);
  ASSERT_EQ(r.diagnostics.size(), 1u);
  EXPECT_NE(r.diagnostics[0].find("consensus"), std::string::npos) << r.diagnostics[0];
  EXPECT_NE(r.diagnostics[0].find("controller.rho"), std::string::npos) << r.diagnostics[0];
  EXPECT_TRUE(any_mentions(r.warnings, "controller.rho"));  // and so in the summary's warnings
  const summary::Summary s = to_summary(r);
  EXPECT_TRUE(any_mentions(std::vector<std::string>(s.warnings().begin(), s.warnings().end()), "controller.rho"));
}

TEST(ConsensusDiagnostics, Eta3Of5000WithRho4000DoesNotWarn) {
  const RunResult r = run_scenario(paper({{"controller.eta3", "5000"}, {"controller.rho", "4000"}}));
  EXPECT_EQ(r.metrics.collisions, 0);
  EXPECT_TRUE(r.diagnostics.empty()) << r.diagnostics.front();
}
