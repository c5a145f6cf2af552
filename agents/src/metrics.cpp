#include "dmpc/agents/metrics.hpp"

#include <cmath>
#include <limits>
#include <numbers>
#include <set>

#include "dmpc/agents/spatial_grid.hpp"
#include "dmpc/core/time.hpp"

namespace dmpc::agents {

namespace {

// The metrics of `steps` steps of `n` robots, row(k, i) being robot i's state at step k.
template <class Row>
RunMetrics metrics_of(Row row_of, std::size_t steps, std::size_t n, double r, double phi_tol, double window) {
  RunMetrics m;
  m.min_distance = std::numeric_limits<double>::infinity();
  std::set<std::pair<int, int>> collided;
  // The step index of the last violation (-1: none): the convergence time is the next
  // step's time as logged, not last + dt, which carries the sum's rounding (29.700000000000003
  // + 0.1 = 29.800000000000004 where the log says 29.8).
  std::ptrdiff_t last_bad = -1;
  bool ever_bad_at_end = false;
  std::vector<std::ptrdiff_t> robot_last_bad(n, -1);
  std::vector<char> robot_bad_at_end(n, 0);
  std::vector<Vec2> pos(n);
  for (std::size_t k = 0; k < steps; ++k) {
    double maxphi = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const StateRecord& ri = row_of(k, i);
      maxphi = std::max(maxphi, std::abs(ri.phi));
      pos[i] = ri.x;
      const bool bad = std::abs(ri.phi) >= phi_tol;
      if (bad) robot_last_bad[i] = static_cast<std::ptrdiff_t>(k);
      if (k + 1 == steps) robot_bad_at_end[i] = bad;
    }
    // The grid visits a subset of the pairs that provably holds the minimum and every
    // pair closer than 2 r, with the all-pairs expression: the same bits (spatial_grid.hpp).
    const PairScan scan = scan_pairs(pos, 2 * r);
    m.min_distance = std::min(m.min_distance, scan.min_distance);
    for (const auto& [i, j] : scan.close) {
      if (collided.insert({i, j}).second) {
        ++m.collisions;
        if (m.first_collision_t < 0) m.first_collision_t = row_of(k, static_cast<std::size_t>(i)).t;
      }
    }
    if (maxphi >= phi_tol) last_bad = static_cast<std::ptrdiff_t>(k);
    if (k + 1 == steps) {
      m.final_max_abs_phi = maxphi;
      ever_bad_at_end = maxphi >= phi_tol;
    }
  }
  // Converged at the first step after the last violation, which exists: the last step is
  // not a violation.
  // Times as the log gives them (exact_seconds: t_ns / 1e9, not the records' t_ns * 1e-9).
  const auto after = [&](std::ptrdiff_t k, std::size_t i) {
    return k < 0 ? 0.0 : exact_seconds(row_of(static_cast<std::size_t>(k) + 1, i).t);
  };
  if (m.first_collision_t >= 0) m.first_collision_t = exact_seconds(m.first_collision_t);
  if (!ever_bad_at_end) m.convergence_time = after(last_bad, 0);
  m.robot_convergence_time.assign(n, -1.0);
  for (std::size_t i = 0; i < n; ++i)
    if (!robot_bad_at_end[i]) m.robot_convergence_time[i] = after(robot_last_bad[i], i);
  // Angular speed over the last `window` seconds, from the unwrapped polar angle.
  const double T = row_of(steps - 1, n - 1).t;
  m.angular_speed.assign(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    double total = 0, t0 = -1, prev = 0;
    for (std::size_t k = 0; k < steps; ++k) {
      const StateRecord& row = row_of(k, i);
      if (row.t < T - window - 1e-9) continue;
      const double a = std::atan2(row.x.y(), row.x.x());
      if (t0 < 0) t0 = row.t;
      else {
        double da = a - prev;
        while (da > std::numbers::pi) da -= 2 * std::numbers::pi;
        while (da < -std::numbers::pi) da += 2 * std::numbers::pi;
        total += da;
      }
      prev = a;
    }
    m.angular_speed[i] = T > t0 ? total / (T - t0) : 0.0;
    if (i == 0) m.angular_window = T > t0 ? T - t0 : 0.0;
  }
  return m;
}

}  // namespace

RunMetrics compute_metrics(const std::vector<StateRecord>& s, int robots, double r, double phi_tol, double window) {
  const auto n = static_cast<std::size_t>(robots);
  if (s.empty() || n == 0 || s.size() % n != 0) return {};
  return metrics_of([&](std::size_t k, std::size_t i) -> const StateRecord& { return s[k * n + i]; }, s.size() / n, n, r,
                    phi_tol, window);
}

RunMetrics compute_metrics(const std::vector<const std::vector<StateRecord>*>& per_robot, double r, double phi_tol,
                           double window) {
  if (per_robot.empty() || per_robot[0]->empty()) return {};
  const std::size_t steps = per_robot[0]->size();
  for (const auto* p : per_robot)
    if (p->size() != steps) return {};
  return metrics_of([&](std::size_t k, std::size_t i) -> const StateRecord& { return (*per_robot[i])[k]; }, steps,
                    per_robot.size(), r, phi_tol, window);
}

}  // namespace dmpc::agents
