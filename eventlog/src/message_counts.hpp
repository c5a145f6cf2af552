#pragma once
// The message records of a log of level 'states' (docs/EVENTLOG.md, "Log levels"),
// counted instead of stored: per MPC cycle (the message's own, from its label), kind,
// sender, receiver and fate, the number of records and their bytes. A broadcast is counted
// with no receiver and no fate; an out_of_range decision (the receiver is no neighbour:
// nothing was sent to it or lost) with no receiver, per sender. A cycle's counts are handed out once two later cycles have
// begun to send (its decisions are made by then, unless a latency spans two cycles); a
// decision that comes later still starts a new count, so that a key may have more than one
// row (readers sum them). Handed out in key order: nothing depends on hash order.
// Writer side only.
#include <cstdint>
#include <map>
#include <string>
#include <unordered_map>
#include <vector>

#include "dmpc/core/trace.hpp"
#include "row_buffers.hpp"  // CountRow

namespace dmpc::eventlog {

class MessageCounts {
 public:
  explicit MessageCounts(const std::vector<std::string>& fates) : fates_(fates) {}
  // Counts a msg.tx or msg.rx record; false if it has no count to go in (a negative
  // node, an unknown fate, a field out of range): it is then stored whole.
  bool add_tx(const TraceRecord& r);
  bool add_rx(const TraceRecord& r);
  // Appends the counts of every cycle two or more before the latest one to `out`, or of
  // every cycle with `all`, and forgets them.
  void take(std::vector<CountRow>& out, bool all);
  void clear() { cycles_.clear(); }

 private:
  struct Count {
    std::int64_t messages = 0, bytes = 0;
  };
  bool add(std::int64_t cycle, std::int64_t kind, std::int64_t src, std::int64_t dst, std::int64_t fate, std::int64_t bytes);
  // Key: src << 40 | (dst + 1) << 16 | kind << 8 | fate (a broadcast: dst + 1 = 0, fate 255).
  std::map<std::int64_t, std::unordered_map<std::uint64_t, Count>> cycles_;
  std::int64_t latest_ = 0;
  const std::vector<std::string>& fates_;
};

}  // namespace dmpc::eventlog
