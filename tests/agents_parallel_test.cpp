// The robots' controllers solve at the same time on different threads (Simulation::offload
// at --threads > 1) with the bits of one thread: no controller, solver or curve shares
// mutable state with another (docs/DETERMINISM.md, "Multi-core runs"). Also the test to
// run under -fsanitize=thread.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <vector>

#include "dmpc/agents/controller.hpp"
#include "dmpc/agents/curve.hpp"
#include "dmpc/core/simulation.hpp"

using namespace dmpc;
using namespace dmpc::agents;

namespace {

constexpr int kRobots = 40;

struct Outcome {
  std::vector<double> thetas;  // every pair's theta after each iteration, robot by robot
  std::vector<double> costs;
};

Task<void> robot(Simulation& sim, RobotController& ctl, std::vector<SolveResult>& results) {
  for (int k = 0; k < 4; ++k) {
    SolveResult r;
    co_await sim.offload([&] { r = ctl.solve(); });
    results.push_back(r);
    ctl.update_duals();
  }
}

// kRobots robots on a ring 0.8 m apart (two neighbours within 1 m), about the circle of
// the same radius; four offloaded solves each, on `threads` threads.
Outcome swarm(unsigned threads) {
  const double R = 0.8 * kRobots / (2 * std::numbers::pi);
  const auto curve = CurveRegistry::instance().make("circle", {{"r", R}});
  std::vector<Vec2> x;
  for (int i = 0; i < kRobots; ++i) {
    const double a = 2 * std::numbers::pi * i / kRobots;
    x.emplace_back((R + 0.1 * (i % 3)) * std::cos(a), (R + 0.1 * (i % 3)) * std::sin(a));
  }
  std::vector<std::unique_ptr<RobotController>> ctl;
  for (int i = 0; i < kRobots; ++i) {
    ctl.push_back(std::make_unique<RobotController>(i, *curve, ControllerConfig{}, make_solver("newton")));
    std::vector<NeighbourInfo> nbrs;
    for (int j : {(i + kRobots - 1) % kRobots, (i + 1) % kRobots}) nbrs.push_back({j, x[static_cast<std::size_t>(j)], {0.5, 0.5}});
    std::sort(nbrs.begin(), nbrs.end(), [](const NeighbourInfo& a, const NeighbourInfo& b) { return a.id < b.id; });
    ctl.back()->begin_cycle(x[static_cast<std::size_t>(i)], nbrs);
  }
  Simulation sim;
  sim.set_threads(threads);
  std::vector<std::vector<SolveResult>> results(kRobots);
  for (int i = 0; i < kRobots; ++i) sim.spawn(robot(sim, *ctl[static_cast<std::size_t>(i)], results[static_cast<std::size_t>(i)]), "r");
  sim.run();
  EXPECT_EQ(sim.offload_batches(), 4u) << "each iteration's solves are one batch";
  Outcome o;
  for (int i = 0; i < kRobots; ++i) {
    for (const auto& [j, p] : ctl[static_cast<std::size_t>(i)]->pairs()) {
      o.thetas.push_back(p.theta.x());
      o.thetas.push_back(p.theta.y());
    }
    for (const SolveResult& r : results[static_cast<std::size_t>(i)]) o.costs.push_back(r.cost);
  }
  return o;
}

}  // namespace

TEST(ParallelSolves, ControllersSolvingOnTwoOrThreeThreadsGiveTheBitsOfOneThread) {
  const Outcome one = swarm(1);
  ASSERT_EQ(one.costs.size(), 4u * kRobots);
  for (unsigned threads : {2u, 3u}) {
    const Outcome o = swarm(threads);
    EXPECT_EQ(o.thetas, one.thetas) << threads << " threads";  // exact: bit for bit
    EXPECT_EQ(o.costs, one.costs) << threads << " threads";
  }
}
