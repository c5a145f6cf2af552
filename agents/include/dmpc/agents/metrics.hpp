#pragma once
// Run metrics computed from the per-step states (the same for ideal and networked runs).
//   min_distance: over all steps and pairs;  collisions: pairs that ever came closer than
//   2 r (each unordered pair counted once), first_collision_t the earliest such time;
//   final_max_abs_phi: max_i |phi(x_i(T))|;
//   convergence_time: earliest t after which max_i |phi| stays below `phi_tol` (-1 if never);
//   robot_convergence_time[i]: the same for robot i alone, |phi_i| (-1 if never); the
//   team's convergence_time is the largest of them when all converged;
//   angular_speed[i]: mean rate of the unwrapped polar angle about the origin over the last
//   `window` seconds [rad/s] (> 0 counter-clockwise).
// The pair metrics use a uniform grid (spatial_grid.hpp), O(n log n) per step, with the
// same values, to the bit, as the all-pairs loop that defines them.
#include <vector>

#include "dmpc/agents/team.hpp"

namespace dmpc::agents {

struct RunMetrics {
  double min_distance = 0;
  int collisions = 0;
  double first_collision_t = -1;
  double final_max_abs_phi = 0;
  double convergence_time = -1;
  std::vector<double> robot_convergence_time;
  std::vector<double> angular_speed;
  double angular_window = 0;  // the span the angular speeds are over [s]: the window, or all of a shorter run
};

// `states` ordered by time then robot, as IdealTeam produces them.
// The window of the angular speed, unless one is given: the last 10 s (all of a shorter run).
inline constexpr double kAngularWindowS = 10.0;
RunMetrics compute_metrics(const std::vector<StateRecord>& states, int robots, double robot_radius,
                           double phi_tol = 0.05, double window = kAngularWindowS);
// The same, bit for bit, from each robot's states (robot i's k-th record at step k; every
// robot the same number of steps, else no metrics), without interleaving them first.
RunMetrics compute_metrics(const std::vector<const std::vector<StateRecord>*>& per_robot, double robot_radius,
                           double phi_tol = 0.05, double window = kAngularWindowS);

}  // namespace dmpc::agents
