#include "dmpc/netsim/phy/shadowing.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "dmpc/core/rng.hpp"

namespace dmpc::netsim::phy {

LogNormalShadowing::LogNormalShadowing(double sigma_db, std::uint64_t seed) : sigma_db_(sigma_db), seed_(seed) {
  if (!std::isfinite(sigma_db) || sigma_db < 0) throw std::invalid_argument("sigma_db must be finite and >= 0");
}

double LogNormalShadowing::loss_db(NodeId a, NodeId b) const {
  if (sigma_db_ == 0) return 0.0;
  // Node ids are non-negative in the medium; the cast keeps a negative id distinct too.
  const auto lo = static_cast<std::uint64_t>(static_cast<std::uint32_t>(std::min(a, b)));
  const auto hi = static_cast<std::uint64_t>(static_cast<std::uint32_t>(std::max(a, b)));
  RngStream s(seed_, stream_key("phy.shadowing", lo, hi));
  return s.normal(0.0, sigma_db_);
}

}  // namespace dmpc::netsim::phy
