#pragma once
// Basic netsim vocabulary: node ids, positions, message labels and fates.
#include <array>
#include <cmath>
#include <cstdint>
#include <string_view>

#include "dmpc/core/trace.hpp"

namespace dmpc::netsim {

using NodeId = std::int32_t;

struct Point {
  double x = 0, y = 0;
};
inline double distance(Point a, Point b) {
  const double dx = a.x - b.x, dy = a.y - b.y;
  return std::sqrt(dx * dx + dy * dy);
}

// Labels a sender attaches to a message so that traces and logs can name it. The medium
// never interprets them (it moves opaque bytes). Packed into trace records as core defines.
using MessageMeta = dmpc::MessageLabel;

// The fate of one message at one receiver; every decision is traced with one of these.
// The codes are stable (the log's `fates` table and receptions.fate store them): new fates
// are appended. The last six are decided by a physical channel (docs/CHANNEL.md):
//   collision          the frame would have been received alone; interference made it fail
//   below_sensitivity  too weak to be received even alone (path loss, fading, noise)
//   half_duplex        the receiver was transmitting during the frame
//   mac_queue_full     the sender's MAC queue was full: the frame never went on the air
//   preamble_missed    the receiver was locked onto another frame, or interference hid the
//                      preamble; alone it would have been received
//   mac_queue_expired  the frame waited in the sender's MAC queue longer than its lifetime
//                      (ns-3's WifiMacQueue MaxDelay): discarded, it never went on the air
enum class Fate : std::uint8_t {
  delivered,
  out_of_range,
  random_loss,
  burst_loss,
  link_down,
  node_down,
  queue_full,
  decode_error,
  collision,
  below_sensitivity,
  half_duplex,
  mac_queue_full,
  preamble_missed,
  mac_queue_expired,
};
constexpr std::size_t kFateCount = 14;
constexpr std::array<std::string_view, kFateCount> kFateNames{
    "delivered", "out_of_range",      "random_loss", "burst_loss",     "link_down",      "node_down",      "queue_full",
    "decode_error", "collision", "below_sensitivity", "half_duplex", "mac_queue_full", "preamble_missed",
    "mac_queue_expired"};
constexpr std::string_view to_string(Fate f) { return kFateNames[static_cast<std::size_t>(f)]; }

}  // namespace dmpc::netsim
