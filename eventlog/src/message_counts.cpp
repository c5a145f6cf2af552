#include "message_counts.hpp"

#include <algorithm>

#include "dmpc/core/trace_kinds.hpp"

namespace dmpc::eventlog {

namespace {
constexpr std::int64_t kMaxNode = (std::int64_t{1} << 24) - 2;  // dst + 1 in 24 bits
constexpr std::int64_t kSent = 255;                              // the fate field of a broadcast
}  // namespace

CountRow count_row(const TraceRecord& r) {
  CountRow c{r.a, r.node, r.peer, static_cast<std::int32_t>(r.c)};
  for (std::size_t k = 0; k < c.messages.size(); ++k) {
    c.messages[k] = static_cast<std::int64_t>(r.v[k]);
    c.bytes[k] = static_cast<std::int64_t>(r.v[k + c.messages.size()]);
  }
  return c;
}

// An internal record, not a trace kind (it never reaches the fingerprint or `events`):
// it only carries a row from the recording side to the router. Counts and bytes are
// exact as doubles below 2^53.
TraceRecord count_record(const CountRow& c) {
  static_assert(2 * kCountedKinds <= std::tuple_size_v<decltype(TraceRecord::v)>);
  TraceRecord r{.t = {}, .kind = kCounted, .node = c.src, .peer = c.dst, .a = c.cycle, .b = 0, .c = c.fate, .d = 0,
                .cause = {}, .v = {}, .nv = 2 * kCountedKinds, .wall = -1, .blob = {}};
  for (std::size_t k = 0; k < c.messages.size(); ++k) {
    r.v[k] = static_cast<double>(c.messages[k]);
    r.v[k + c.messages.size()] = static_cast<double>(c.bytes[k]);
  }
  return r;
}

MessageCounts::MessageCounts(std::vector<std::string> fates) : fates_(std::move(fates)) {
  out_of_range_ = fate_index("out_of_range");
}

std::size_t MessageCounts::fate_index(std::string_view fate) const {
  std::size_t f = 0;
  while (f < fates_.size() && !trace::same_text(fates_[f], fate)) ++f;
  return f;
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
  if (src < 0 || src > kMaxNode || dst < -1 || dst > kMaxNode || kind < 1 || kind > kCountedKinds || fate < 0 ||
      fate > kSent || bytes < 0)
    return false;
  const auto key = static_cast<std::uint64_t>(dst + 1) << 8 | static_cast<std::uint64_t>(fate);
  Table& t = table(cycle);
  const auto s = static_cast<std::size_t>(src);
  if (s >= t.by_src.size()) t.by_src.resize(s + 1);
  std::vector<Count>& list = t.by_src[s];
  if (list.empty()) t.used.push_back(static_cast<std::int32_t>(src));
  auto it = list.begin();
  while (it != list.end() && it->key != key) ++it;
  if (it == list.end()) it = list.insert(it, {key, {}, {}});
  const auto k = static_cast<std::size_t>(kind - 1);
  ++it->messages[k];
  it->bytes[k] += bytes;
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
  const std::size_t fate = fate_index(rx.fate);
  if (fate == fates_.size() || static_cast<std::int64_t>(fate) >= kSent) return false;
  // Out of range (not a neighbour: neither sent to nor lost) is counted per sender only.
  const std::int64_t dst = fate == out_of_range_ ? -1 : rx.dst;
  return add(rx.label.cycle, rx.label.kind, rx.src, dst, static_cast<std::int64_t>(fate), rx.size_bytes);
}

void MessageCounts::take(std::vector<CountRow>& out, bool all) {
  while (!cycles_.empty() && (all || cycles_.begin()->first + 2 <= latest_)) {
    auto node = cycles_.extract(cycles_.begin());
    Table& t = node.mapped();
    std::sort(t.used.begin(), t.used.end());
    for (const std::int32_t src : t.used) {
      std::vector<Count>& list = t.by_src[static_cast<std::size_t>(src)];
      std::sort(list.begin(), list.end(), [](const Count& a, const Count& b) { return a.key < b.key; });
      for (const Count& c : list) {
        const auto fate = static_cast<std::int32_t>(c.key & 0xff);
        out.push_back({node.key(), src, static_cast<std::int32_t>(c.key >> 8) - 1, fate == kSent ? -1 : fate, c.messages,
                       c.bytes});
      }
      list.clear();
    }
    t.used.clear();
    if (node.key() == last_cycle_) last_ = nullptr;
    spare_.push_back(std::move(t));
  }
}

void MessageCounts::clear() {
  cycles_.clear();
  last_ = nullptr;
}

}  // namespace dmpc::eventlog
