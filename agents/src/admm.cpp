#include "dmpc/agents/admm.hpp"

#include <algorithm>
#include <cmath>

namespace dmpc::agents {

Vec2 z_update(const Vec2& own_theta, const Vec2& own_y, std::span<const Contribution> c, double rho) {
  Vec2 s = own_theta + own_y / rho;
  for (const Contribution& k : c) s += k.theta + k.y / rho;
  return s / static_cast<double>(c.size() + 1);
}

Residuals residuals(const PairMap& pairs, double rho) {
  double r = 0, d = 0;
  for (const auto& [j, p] : pairs) {
    r += (p.theta - p.z).squaredNorm();
    d += (p.z - p.z_prev).squaredNorm();
  }
  return {std::sqrt(r), rho * std::sqrt(d)};
}

Residuals tolerances(const PairMap& pairs, const StopTolerance& tol) {
  double t = 0, z = 0, y = 0;
  for (const auto& [j, p] : pairs) {
    t += p.theta.squaredNorm();
    z += p.z.squaredNorm();
    y += p.y.squaredNorm();
  }
  const double sqrt_p = std::sqrt(2.0 * static_cast<double>(pairs.size()));
  return {sqrt_p * tol.eps_abs + tol.eps_rel * std::max(std::sqrt(t), std::sqrt(z)), sqrt_p * tol.eps_abs + tol.eps_rel * std::sqrt(y)};
}

}  // namespace dmpc::agents
