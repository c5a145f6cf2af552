#include "message_counts.hpp"

#include <algorithm>

#include "dmpc/core/trace_kinds.hpp"

namespace dmpc::eventlog {

namespace {
constexpr std::int64_t kMaxNode = (std::int64_t{1} << 24) - 2;  // dst + 1 in 24 bits
constexpr std::int64_t kSent = 255;                              // the fate field of a broadcast
}  // namespace

bool MessageCounts::add(std::int64_t cycle, std::int64_t kind, std::int64_t src, std::int64_t dst, std::int64_t fate,
                        std::int64_t bytes) {
  if (src < 0 || src > kMaxNode || dst < -1 || dst > kMaxNode || kind < 0 || kind > 255 || fate < 0 || fate > kSent ||
      bytes < 0)
    return false;
  const auto key = static_cast<std::uint64_t>(src) << 40 | static_cast<std::uint64_t>(dst + 1) << 16 |
                   static_cast<std::uint64_t>(kind) << 8 | static_cast<std::uint64_t>(fate);
  Count& c = cycles_[cycle][key];
  ++c.messages;
  c.bytes += bytes;
  latest_ = std::max(latest_, cycle);
  return true;
}

bool MessageCounts::add_tx(const TraceRecord& r) {
  const auto tx = trace::from<trace::MsgTx>(r);
  return add(tx.label.cycle, tx.label.kind, tx.src, -1, kSent, tx.size_bytes);
}

bool MessageCounts::add_rx(const TraceRecord& r) {
  const auto rx = trace::from<trace::MsgRx>(r);
  if (rx.dst < 0) return false;
  std::size_t fate = 0;
  while (fate < fates_.size() && fates_[fate] != rx.fate) ++fate;
  if (fate == fates_.size() || static_cast<std::int64_t>(fate) >= kSent) return false;
  // Out of range (not a neighbour: neither sent to nor lost) is counted per sender only.
  const std::int64_t dst = fates_[fate] == "out_of_range" ? -1 : rx.dst;
  return add(rx.label.cycle, rx.label.kind, rx.src, dst, static_cast<std::int64_t>(fate), rx.size_bytes);
}

void MessageCounts::take(std::vector<CountRow>& out, bool all) {
  std::vector<std::pair<std::uint64_t, Count>> sorted;
  while (!cycles_.empty() && (all || cycles_.begin()->first + 2 <= latest_)) {
    const auto node = cycles_.extract(cycles_.begin());
    sorted.assign(node.mapped().begin(), node.mapped().end());
    std::sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    for (const auto& [key, c] : sorted) {
      const auto fate = static_cast<std::int32_t>(key & 0xff);
      out.push_back({node.key(), static_cast<std::int32_t>((key >> 8) & 0xff), static_cast<std::int32_t>(key >> 40),
                     static_cast<std::int32_t>((key >> 16) & 0xffffff) - 1, fate == kSent ? -1 : fate, c.messages, c.bytes});
    }
  }
}

}  // namespace dmpc::eventlog
