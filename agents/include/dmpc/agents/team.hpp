#pragma once
// The ideal-network team loop: Algorithm 1 run synchronously for the whole team with
// perfect, instant communication, the plant integrated every dt. It is the baseline and
// the test oracle for the networked simulator, which must reproduce it within 1e-9 when
// the network is ideal.
//
// Per cycle: Xi_i = {j : |x_i - x_j| <= range} from the true positions; n_max ADMM
// iterations (all solve; z_i from the neighbours' copies; y from the neighbours' z); every
// robot applies its theta (ApplyRule) for dt.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "dmpc/agents/controller.hpp"

namespace dmpc::agents {

struct TeamConfig {
  ControllerConfig controller;
  std::vector<Vec2> start;
  double range = 1.0;  // delta [m]
  double dt = 0.1;     // MPC period [s]
  int cycles = 600;    // duration / dt
  Integrator plant_integrator = Integrator::rk4;
  int plant_substeps = 4;
  std::string solver = "newton";
  SolverOptions solver_options;
  double robot_radius = 0.3;
};

// One row per robot per plant step (t = k dt, k = 0..cycles).
struct StateRecord {
  double t;
  int robot;
  Vec2 x;
  Vec2 theta;  // applied during [t, t + dt) (the last applied for the final row)
  double phi;
};

struct IterationRecord {
  int cycle, iteration, robot;
  Residuals res;
  SolveResult solve;
};

class IdealTeam {
 public:
  IdealTeam(const Curve& curve, TeamConfig cfg);
  // Runs one MPC cycle and one plant step.
  void step();
  void run();
  int cycle() const { return cycle_; }
  const std::vector<Vec2>& positions() const { return x_; }
  const std::vector<StateRecord>& states() const { return states_; }
  const std::vector<IterationRecord>& iterations() const { return iters_; }
  const TeamConfig& config() const { return cfg_; }
  const RobotController& robot(int i) const { return *robots_[static_cast<std::size_t>(i)]; }
  // Called before every local solve with (robot, problem, warm start); for benchmarks.
  std::function<void(int, const Problem&, const Eigen::VectorXd&)> on_solve;

 private:
  void record_states(double t);
  const Curve* curve_;
  TeamConfig cfg_;
  std::vector<std::unique_ptr<RobotController>> robots_;
  std::vector<Vec2> x_, applied_;
  std::vector<StateRecord> states_;
  std::vector<IterationRecord> iters_;
  int cycle_ = 0;
};

// Neighbour sets by true distance: out[i] = sorted j != i with |x_i - x_j| <= range.
std::vector<std::vector<int>> neighbour_sets(const std::vector<Vec2>& x, double range);

// The centralised problem (5) at positions x: all agents, regularisation on every agent,
// each unordered pair within range once with weight 2 eta3, no ADMM terms.
Problem global_problem(const Curve& curve, const ControllerConfig& cfg, const std::vector<Vec2>& x, double range);

// The centralised baseline: each cycle solves the global problem (warm-started from the
// last cycle) and applies its theta.
class CentralizedTeam {
 public:
  CentralizedTeam(const Curve& curve, TeamConfig cfg, const std::string& solver = "ipopt");
  void step();
  void run();
  const std::vector<StateRecord>& states() const { return states_; }
  const std::vector<SolveResult>& solves() const { return solves_; }

 private:
  const Curve* curve_;
  TeamConfig cfg_;
  std::unique_ptr<Solver> solver_;
  std::vector<Vec2> x_;
  Eigen::VectorXd theta_;
  std::vector<StateRecord> states_;
  std::vector<SolveResult> solves_;
  int cycle_ = 0;
};

// The paper scenario as reconstructed in docs/MODEL.md: 8 robots on x = 4, y = -2.45 + 0.7 k.
TeamConfig paper_team_config();

}  // namespace dmpc::agents
