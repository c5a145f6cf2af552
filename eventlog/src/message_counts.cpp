#include "message_counts.hpp"

#include <algorithm>

#include "dmpc/core/trace_kinds.hpp"

namespace dmpc::eventlog {

namespace {
constexpr std::int64_t kMaxNode = (std::int64_t{1} << 24) - 2;  // dst + 1 in 24 bits
constexpr std::int64_t kSent = 255;                              // the fate field of a broadcast
}  // namespace

MessageCounts::Slot& MessageCounts::Table::find(std::uint64_t key) {
  if (2 * (used + 1) > slots.size()) grow();
  const std::size_t mask = slots.size() - 1;
  std::size_t i = (key * 0x9E3779B97F4A7C15ull) >> 20 & mask;  // Fibonacci hashing
  while (slots[i].key != 0 && slots[i].key != key) i = (i + 1) & mask;
  if (slots[i].key == 0) {
    slots[i].key = key;
    ++used;
  }
  return slots[i];
}

void MessageCounts::Table::grow() {
  std::vector<Slot> old(std::max<std::size_t>(1024, 2 * slots.size()));
  old.swap(slots);
  used = 0;
  for (const Slot& s : old)
    if (s.key != 0) find(s.key) = s;
}

MessageCounts::Table& MessageCounts::table(std::int64_t cycle) {
  if (cycle == last_cycle_ && last_) return *last_;
  auto it = cycles_.find(cycle);
  if (it == cycles_.end()) {
    Table t;
    if (!spare_.empty()) {
      t = std::move(spare_.back());
      spare_.pop_back();
    }
    it = cycles_.emplace(cycle, std::move(t)).first;
  }
  last_cycle_ = cycle;
  last_ = &it->second;  // std::map: stable until the cycle is taken
  return *last_;
}

bool MessageCounts::add(std::int64_t cycle, std::int64_t kind, std::int64_t src, std::int64_t dst, std::int64_t fate,
                        std::int64_t bytes) {
  if (src < 0 || src > kMaxNode || dst < -1 || dst > kMaxNode || kind <= 0 || kind > 255 || fate < 0 || fate > kSent ||
      bytes < 0)
    return false;
  const auto key = static_cast<std::uint64_t>(src) << 40 | static_cast<std::uint64_t>(dst + 1) << 16 |
                   static_cast<std::uint64_t>(kind) << 8 | static_cast<std::uint64_t>(fate);
  Slot& c = table(cycle).find(key);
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
  std::vector<Slot> sorted;
  while (!cycles_.empty() && (all || cycles_.begin()->first + 2 <= latest_)) {
    auto node = cycles_.extract(cycles_.begin());
    Table& t = node.mapped();
    sorted.clear();
    for (Slot& s : t.slots)
      if (s.key != 0) {
        sorted.push_back(s);
        s = Slot{};
      }
    t.used = 0;
    std::sort(sorted.begin(), sorted.end(), [](const Slot& a, const Slot& b) { return a.key < b.key; });
    for (const Slot& c : sorted) {
      const auto fate = static_cast<std::int32_t>(c.key & 0xff);
      out.push_back({node.key(), static_cast<std::int32_t>((c.key >> 8) & 0xff), static_cast<std::int32_t>(c.key >> 40),
                     static_cast<std::int32_t>((c.key >> 16) & 0xffffff) - 1, fate == kSent ? -1 : fate, c.messages, c.bytes});
    }
    if (node.key() == last_cycle_) last_ = nullptr;
    spare_.push_back(std::move(t));
  }
}

void MessageCounts::clear() {
  cycles_.clear();
  last_ = nullptr;
}

}  // namespace dmpc::eventlog
