#pragma once
// TdmaMac: one node's slot in a fixed TDMA frame, as robot swarms often schedule a shared
// radio. The frame has one slot per node, in node order, repeating from t = 0:
//   slot length L = guard + airtime of the largest frame the slot must hold,
//   node i transmits in [k N L + i L + guard, k N L + (i + 1) L), k = 0, 1, ...
// A frame waits for its node's next slot; one frame per slot, FIFO. No two nodes ever
// transmit at once, so there are no collisions within the team (the cost is the wait: up
// to N L per frame). A frame longer than the slot cannot be sent and is refused at enqueue.
//
// Invariants: calls come in non-decreasing time; the queue holds at most queue_limit frames
// (0: unlimited).
#include <cstdint>
#include <deque>
#include <optional>

#include "dmpc/core/time.hpp"

namespace dmpc::netsim::mac {

struct TdmaConfig {
  Duration slot{};   // L, guard included
  Duration guard{};
  std::uint32_t nodes = 1;
  std::uint32_t queue_limit = 500;
};

template <class Frame>
class TdmaMac {
 public:
  TdmaMac(const TdmaConfig& cfg, std::uint32_t node) : cfg_(cfg), node_(node) {}

  // False if the queue is full or the frame's airtime does not fit the slot.
  bool enqueue(Frame& f, Duration airtime) {  // moves from f only when it is queued
    if (airtime > cfg_.slot - cfg_.guard) return false;
    if (cfg_.queue_limit > 0 && queue_.size() >= cfg_.queue_limit) return false;
    queue_.push_back(std::move(f));
    return true;
  }
  // The start of the next transmission opportunity at or after max(now, the end of this
  // node's last used slot); nullopt with an empty queue.
  std::optional<Time> next_access(Time now) const {
    if (queue_.empty()) return std::nullopt;
    const Time from = now > used_until_ ? now : used_until_;
    const std::int64_t frame = cfg_.slot.ns() * static_cast<std::int64_t>(cfg_.nodes);
    const std::int64_t offset = cfg_.slot.ns() * static_cast<std::int64_t>(node_) + cfg_.guard.ns();
    std::int64_t k = (from.ns() - offset) / frame;
    if (from.ns() - offset < 0) k = 0;
    Time t = Time::from_ns(k * frame + offset);
    if (t < from) t = Time::from_ns((k + 1) * frame + offset);
    return t;
  }
  std::optional<Frame> take(Time now) {
    const auto at = next_access(now);
    if (!at || *at != now) return std::nullopt;
    Frame f = std::move(queue_.front());
    queue_.pop_front();
    used_until_ = now + (cfg_.slot - cfg_.guard);
    return f;
  }
  std::size_t queued() const { return queue_.size(); }

 private:
  TdmaConfig cfg_;
  std::uint32_t node_;
  std::deque<Frame> queue_;
  Time used_until_{};
};

}  // namespace dmpc::netsim::mac
