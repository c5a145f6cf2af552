#include "dmpc/core/trace.hpp"

#include <cmath>
#include <cstdio>

#include "dmpc/core/ops.hpp"
#include "dmpc/core/rng.hpp"

namespace dmpc {

const char* to_string(OpState s) {
  switch (s) {
    case OpState::pending: return "pending";
    case OpState::done: return "done";
    case OpState::timed_out: return "timed_out";
    case OpState::cancelled: return "cancelled";
  }
  return "?";
}

void MemorySink::do_record(const TraceRecord& r) {
  records_.push_back(Owned{r.t, std::string(r.kind), r.node, r.peer, r.a, r.b, r.c, r.d, std::string(r.cause), r.v, r.nv, r.wall});
}

std::size_t MemorySink::count(std::string_view kind) const {
  std::size_t n = 0;
  for (const auto& r : records_) n += r.kind == kind;
  return n;
}
std::size_t MemorySink::count(std::string_view kind, std::string_view cause) const {
  std::size_t n = 0;
  for (const auto& r : records_) n += (r.kind == kind && r.cause == cause);
  return n;
}

void FingerprintSink::do_record(const TraceRecord& r) {
  std::uint64_t h = h_;
  h = hash_combine(h, static_cast<std::uint64_t>(r.t.ns()));
  h = hash_combine(h, hash_label(r.kind));
  h = hash_combine(h, static_cast<std::uint64_t>(static_cast<std::int64_t>(r.node)));
  h = hash_combine(h, static_cast<std::uint64_t>(static_cast<std::int64_t>(r.peer)));
  h = hash_combine(h, static_cast<std::uint64_t>(r.a));
  h = hash_combine(h, static_cast<std::uint64_t>(r.b));
  h = hash_combine(h, static_cast<std::uint64_t>(r.c));
  h = hash_combine(h, static_cast<std::uint64_t>(r.d));
  h = hash_combine(h, hash_label(r.cause));
  for (std::uint8_t i = 0; i < r.nv; ++i) {
    const double q = r.v[i] * inv_quantum_;
    // Saturate instead of overflowing llround; NaN hashes as a fixed word.
    const std::int64_t k = std::isnan(q) ? INT64_MIN : (q > 9e18 ? INT64_MAX : (q < -9e18 ? INT64_MIN + 1 : std::llround(q)));
    h = hash_combine(h, static_cast<std::uint64_t>(k));
  }
  h_ = h;
  ++n_;
}

std::string FingerprintSink::hex() const {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h_));
  return buf;
}

}  // namespace dmpc
