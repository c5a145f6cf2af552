#pragma once
// ADMM general consensus (Algorithm 1, steps 8-12) as plain state plus pure updates.
//
// Robot i is the fusion centre of its own parameters theta_i. For each j in P_i = Xi_i u {i}
// it keeps a pair: theta_ij (its copy of j's parameters), y_ij (the dual) and z_j (j's
// consensus value as last received; z_i is computed by i itself).
//   step 10:  z_i = 1/(|C_i|+1) sum_{j in C_i u {i}} (theta_ji + y_ji / rho)
//   step 12:  y_ij += rho (theta_ij - z_j)
// C_i = the robots that sent i their copy (theta_ji, y_ji); with a perfect network C_i = Xi_i.
// Residuals per robot: primal r_i = |(theta_ij - z_j)_j|, dual s_i = rho |(z_j - z_j^prev)_j|.
#include <map>
#include <span>
#include <vector>

#include "dmpc/agents/curve.hpp"

namespace dmpc::agents {

struct AdmmPair {
  Vec2 theta = Vec2::Zero();
  Vec2 y = Vec2::Zero();
  Vec2 z = Vec2::Zero();
  Vec2 z_prev = Vec2::Zero();
};

// What robot j sent robot i in step 9: j's copy of theta_i and its dual y_ji.
struct Contribution {
  int from = -1;
  Vec2 theta = Vec2::Zero();
  Vec2 y = Vec2::Zero();
};

struct Residuals {
  double primal = 0;
  double dual = 0;
};

// Step 10. `c` must be ordered by sender id (the sum's order is part of determinism).
Vec2 z_update(const Vec2& own_theta, const Vec2& own_y, std::span<const Contribution> c, double rho);
// Step 12 for one pair.
inline void y_update(AdmmPair& p, double rho) { p.y += rho * (p.theta - p.z); }
// Residuals over the pairs after step 12.
Residuals residuals(const std::map<int, AdmmPair>& pairs, double rho);

}  // namespace dmpc::agents
