#pragma once
// A sender's transmitter: one message on the air at a time, the others wait FIFO behind it.
// A message of `bytes` occupies the transmitter for bytes * 8 / bandwidth seconds; with a
// queue limit L, a message that finds L others still waiting to start is refused
// (queue_full). With bandwidth 0 the transmitter is ideal: every message ends at once.
//
// Invariant: offers come in non-decreasing time order (virtual time never runs back).
// The same class serves the Medium and the replay of a recorded network, which has to
// separate a recorded delay into its transmission part and its latency draw.
#include <cstdint>
#include <deque>

#include "dmpc/core/time.hpp"

namespace dmpc::netsim {

class Transmitter {
 public:
  struct Slot {
    bool queue_full = false;
    Time end{};  // end of transmission (== the offer time when ideal or refused)
  };
  Slot offer(Time now, std::size_t bytes, double bandwidth_bps, std::uint32_t queue_limit) {
    if (bandwidth_bps <= 0) return {false, now};
    while (!waiting_.empty() && waiting_.front() <= now) waiting_.pop_front();
    if (queue_limit > 0 && waiting_.size() >= queue_limit) return {true, now};
    const Duration ser = Duration::from_seconds(static_cast<double>(bytes) * 8.0 / bandwidth_bps);
    const Time start = free_ > now ? free_ : now;
    if (start > now) waiting_.push_back(start);
    free_ = start + ser;
    return {false, free_};
  }

 private:
  Time free_{};                // busy until
  std::deque<Time> waiting_;   // start times of queued messages (for the queue limit)
};

}  // namespace dmpc::netsim
