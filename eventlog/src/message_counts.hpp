#pragma once
// The message records of a log of level 'states' (docs/EVENTLOG.md, "Log levels"),
// counted instead of stored: per MPC cycle (the message's own, from its label), sender,
// receiver and fate, the number of records and their bytes for each message kind (beacon,
// update, consensus: the table edge_counts, one row for the three kinds; the view
// message_counts has a row per kind). A broadcast is counted with no receiver and no fate;
// an out_of_range decision (the receiver is no neighbour: nothing was sent to it or lost)
// with no receiver, per sender. A record of another kind is not counted (it is stored
// whole). A cycle's counts are handed out once two later cycles have
// begun to send (its decisions are made by then, unless a latency spans two cycles); a
// decision that comes later still starts a new count, so that a key may have more than one
// row (readers sum them). Handed out in key order.
// Recording side: the message records are counted where they are recorded, so that only
// the counts reach the writer thread (docs/PERFORMANCE.md, "Log levels"), as records of
// two internal kinds that only the router reads: kSkipped (a = how many records were
// counted since the last record handed over: they keep their sequence numbers) and
// kCounted (one count row: node = src, peer = dst, a = cycle, c = fate, v = the messages
// of each kind, then their bytes).
#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "dmpc/core/trace.hpp"
#include "row_buffers.hpp"  // CountRow

namespace dmpc::eventlog {

inline constexpr std::string_view kSkipped = "log.skipped";
inline constexpr std::string_view kCounted = "log.counted";
// The count row that a kCounted record carries, and the record that carries a row.
CountRow count_row(const TraceRecord& r);
TraceRecord count_record(const CountRow& c);

class MessageCounts {
 public:
  explicit MessageCounts(std::vector<std::string> fates);
  // Counts a msg.tx or msg.rx record; false if it has no count to go in (a negative
  // node, an unknown fate or message kind, a field out of range): it is then stored whole.
  bool add_tx(const TraceRecord& r);
  bool add_rx(const TraceRecord& r);
  // Appends the counts of every cycle two or more before the latest one to `out`, or of
  // every cycle with `all`, and forgets them.
  void take(std::vector<CountRow>& out, bool all);
  // Some cycle's counts would be taken by take(out, false).
  bool settled() const { return !cycles_.empty() && cycles_.begin()->first + 2 <= latest_; }
  void clear();

 private:
  // One cycle's counts, by sender: a short list per sender (its receivers and fates,
  // searched linearly: a broadcast's decisions stay on a few cache lines), keyed by
  // (dst + 1) << 8 | fate (a broadcast: dst + 1 = 0, fate 255). Tables and their lists are
  // reused: no allocation per count once the first cycles have run.
  struct Count {
    std::uint64_t key;
    std::array<std::int64_t, kCountedKinds> messages, bytes;
  };
  struct Table {
    std::vector<std::vector<Count>> by_src;
    std::vector<std::int32_t> used;  // the senders with counts
  };
  bool add(std::int64_t cycle, std::int64_t kind, std::int64_t src, std::int64_t dst, std::int64_t fate, std::int64_t bytes);
  Table& table(std::int64_t cycle);
  std::size_t fate_index(std::string_view fate) const;  // fates_.size(): not a fate
  std::map<std::int64_t, Table> cycles_;
  std::vector<Table> spare_;  // emptied tables, for reuse
  std::int64_t latest_ = 0;
  std::int64_t last_cycle_ = -1;  // the cycle of the last count, and its table
  Table* last_ = nullptr;
  std::vector<std::string> fates_;
  std::size_t out_of_range_;  // its index in fates_ (fates_.size(): none)
};

}  // namespace dmpc::eventlog
