#include "dmpc/agents/admm.hpp"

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

}  // namespace dmpc::agents
