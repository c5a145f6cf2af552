#pragma once
// Log-normal shadowing: an extra loss X ~ Normal(0, sigma_db) in dB, drawn once per
// unordered node pair and fixed for the whole run (obstacles do not move with traffic).
//
// Invariants: loss_db(a, b) == loss_db(b, a) (the channel is reciprocal); the value
// depends only on (seed, min(a, b), max(a, b)), never on how many pairs were asked before
// or in which order, because each pair has its own keyed stream
//   RngStream(seed, stream_key("phy.shadowing", min, max)), draws 0 and 1 (Box-Muller).
// sigma_db = 0 gives 0 dB everywhere. a == b is allowed (it is a pair like any other).
//
// ns-3 has no pair-fixed shadowing in its loss-model chain (its RandomPropagationLossModel
// draws per packet); this follows the log-normal model of Rappaport, "Wireless
// Communications", sec. 4.9.2, with the per-link persistence of INET's
// LogNormalShadowing only in that it is keyed, not stored.
#include <cstdint>

#include "dmpc/netsim/types.hpp"

namespace dmpc::netsim::phy {

class LogNormalShadowing {
 public:
  // sigma_db finite and >= 0, else std::invalid_argument("sigma_db ...").
  LogNormalShadowing(double sigma_db, std::uint64_t seed);
  // Extra loss in dB for the pair, positive = weaker.
  double loss_db(NodeId a, NodeId b) const;
  double sigma_db() const { return sigma_db_; }

 private:
  double sigma_db_;
  std::uint64_t seed_;
};

}  // namespace dmpc::netsim::phy
