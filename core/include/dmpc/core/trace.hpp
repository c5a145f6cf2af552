#pragma once
// The trace interface: every decision of the simulation becomes a typed TraceRecord that
// goes to a TraceSink. The engine never formats or stores records itself; sinks decide
// (discard, keep in memory for tests, hash into a fingerprint, write to SQLite).
//
// `kind` and `cause` must point to storage that outlives the run (string literals): they
// are labels, compared and hashed by content. What each slot of a record means is declared
// per kind, once, in dmpc/core/trace_kinds.hpp: build and read records through it
// (trace::to_record, trace::from) rather than by slot.
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "dmpc/core/time.hpp"

namespace dmpc {

// Labels of a message as carried in trace records: kind (8 bits) << 56 | cycle (32 bits)
// << 16 | iteration (16 bits), in the label of msg.tx and msg.rx records. Defined here so that
// the log writer (which sees only core) and the medium agree on it.
struct MessageLabel {
  std::uint32_t kind = 0;
  std::uint32_t cycle = 0;
  std::uint32_t iteration = 0;
  std::int64_t packed() const {
    return static_cast<std::int64_t>((static_cast<std::uint64_t>(kind & 0xff) << 56) |
                                     (static_cast<std::uint64_t>(cycle) << 16) | (iteration & 0xffff));
  }
  static MessageLabel unpack(std::int64_t w) {
    const auto u = static_cast<std::uint64_t>(w);
    return {static_cast<std::uint32_t>(u >> 56), static_cast<std::uint32_t>((u >> 16) & 0xffffffffu),
            static_cast<std::uint32_t>(u & 0xffff)};
  }
};

struct TraceRecord {
  Time t;
  std::string_view kind;   // e.g. "msg.rx", "plant.step"
  std::int32_t node = -1;  // the acting node/robot, -1 if none
  std::int32_t peer = -1;  // the other party, -1 if none
  std::int64_t a = 0;      // integer slots: their meaning is the kind's (trace_kinds.hpp)
  std::int64_t b = 0;
  std::int64_t c = 0;
  std::int64_t d = 0;
  std::string_view cause;  // e.g. "delivered", "random_loss"; may be empty
  std::array<double, 6> v{};
  std::uint8_t nv = 0;     // how many of v are meaningful
  double wall = -1;        // a measured wall-clock quantity [s] (e.g. solve time), -1 if none;
                           // never part of the fingerprint
  std::string_view blob;   // bytes that the record refers to (a message's encoding), valid
                           // only during record(); not hashed (it is derived from the rest)
};

class TraceSink {
 public:
  virtual ~TraceSink() = default;
  void record(const TraceRecord& r) { do_record(r); }

 private:
  virtual void do_record(const TraceRecord& r) = 0;
};

class NullSink final : public TraceSink {
  void do_record(const TraceRecord&) override {}
};

// Keeps owned copies of every record; for tests.
class MemorySink final : public TraceSink {
 public:
  struct Owned {
    Time t;
    std::string kind;
    std::int32_t node, peer;
    std::int64_t a, b, c, d;
    std::string cause;
    std::array<double, 6> v;
    std::uint8_t nv;
    double wall;
  };
  const std::vector<Owned>& records() const { return records_; }
  std::size_t count(std::string_view kind) const;
  std::size_t count(std::string_view kind, std::string_view cause) const;

 private:
  void do_record(const TraceRecord& r) override;
  std::vector<Owned> records_;
};

// Hashes the record stream: event order, kinds, ids and causes exactly; floating-point
// values rounded to `quantum` (default 1e-9) so that the fingerprint names the behaviour,
// not the last bit. See docs/DETERMINISM.md.
class FingerprintSink final : public TraceSink {
 public:
  explicit FingerprintSink(double quantum = 1e-9) : inv_quantum_(1.0 / quantum) {}
  std::uint64_t value() const { return h_; }
  std::uint64_t records() const { return n_; }
  std::string hex() const;

 private:
  void do_record(const TraceRecord& r) override;
  double inv_quantum_;
  std::uint64_t h_ = 0x6a09e667f3bcc908ULL;
  std::uint64_t n_ = 0;
};

// Forwards each record to several sinks in order.
class TeeSink final : public TraceSink {
 public:
  void add(TraceSink& s) { sinks_.push_back(&s); }

 private:
  void do_record(const TraceRecord& r) override {
    for (TraceSink* s : sinks_) s->record(r);
  }
  std::vector<TraceSink*> sinks_;
};

}  // namespace dmpc
