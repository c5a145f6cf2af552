#pragma once
// The record codec: a TraceRecord encoded compactly in a Chunk, so that the recording
// thread hands the writer thread few bytes (docs/PERFORMANCE.md, "The event log").
// Labels (kind, cause) travel as one-byte numbers from a label table that the recording
// side fills before the first record that uses a number, and the writer side only reads.
// A record's encoding: kind, cause (label numbers; kInline: the string_view follows at the
// end; cause kEmpty), flags, nv, then t and the fields the flags name, nv values, the wall
// time, the blob's size, the inline labels, the blob's bytes. Decoded labels and blobs
// point into the label table or the chunk.
//
// The recording side encodes into a small staging area of its own and moves it into the
// chunk a cache line at a time with non-temporal stores (move_staged). A chunk is reused
// once the writer thread has read it, so its lines sit in the writer core's cache: ordinary
// stores from the recording thread would fetch each line back first (a read for
// ownership), and while those misses drain, the simulation's own stores wait in the store
// buffer. With the full log on the paper scenario and no row stored, that made the run
// cost +23 % of CPU with the writer thread against +10 % inline; +14 % with the staging
// (docs/PERFORMANCE.md, "The recording thread's stores").
#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <memory>
#include <new>
#include <string_view>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "dmpc/core/trace.hpp"

namespace dmpc::eventlog {

// Encoded records in a raw, line-aligned buffer (a std::string would zero-fill its memory
// first).
struct Chunk {
  static constexpr std::size_t kBytes = 64 * 1024, kRecords = 2048;
  static constexpr std::align_val_t kAlign{64};  // a cache line: the codec's moves fill whole lines
  static constexpr std::size_t kSlack = 16 * 1024;  // room past kBytes: the codec's last flush, without growing
  struct Free {
    void operator()(char* p) const { ::operator delete[](p, kAlign); }
  };
  std::unique_ptr<char[], Free> bytes;
  std::size_t size = 0, capacity = 0;
  std::size_t records = 0;
  bool commit = false;  // commit after this chunk
  char* tail(std::size_t n);  // room for n more bytes at bytes[size]
  bool full() const { return size >= kBytes || records >= kRecords; }
  void clear() {
    size = 0;
    records = 0;
    commit = false;
  }
};

// The label numbers of a decoded record, for writer-side caches keyed by label (a number
// names one label for the whole run; kInline: a label not in the table, to be compared by
// its text; cause kEmpty: none).
struct LabelIds {
  static constexpr std::uint8_t kInline = 254, kEmpty = 255;
  std::uint8_t kind = kInline, cause = kInline;
};

class Codec {
 public:
  // Appends r to c: to the staging area, or, if its encoding may exceed kStageRecord bytes
  // (a blob of more than 3952), to c directly after all that is staged. c.records counts r
  // at once; c.size counts staged bytes once they are moved. Recording side.
  void encode(const TraceRecord& r, Chunk& c);
  // Moves every staged byte into c; c then holds all its records (before a hand-over).
  void flush(Chunk& c) { move_staged(c, staged_); }
  // Decodes the record at p into r (and its label numbers into ids); returns the next
  // record's position. Writer side.
  const char* decode(const char* p, TraceRecord& r, LabelIds& ids) const;

 private:
  enum : std::uint8_t { kNode = 1, kPeer = 2, kA = 4, kB = 8, kC = 16, kD = 32, kWall = 64, kBlob = 128 };
  static constexpr std::uint8_t kInline = LabelIds::kInline, kEmpty = LabelIds::kEmpty;
  static constexpr std::size_t kLabels = 250;
  template <class T>
  static char* put(char* p, const T& v) {
    std::memcpy(p, &v, sizeof v);
    return p + sizeof v;
  }
  template <class T>
  static const char* get(const char* p, T& v) {
    std::memcpy(&v, p, sizeof v);
    return p + sizeof v;
  }
  std::uint8_t label_id(std::string_view s);
  std::uint8_t new_label_id(std::string_view s);
  char* encode_at(char* buf, const TraceRecord& r);
  void move_staged(Chunk& c, std::size_t n);

  std::array<std::string_view, kLabels> labels_{};  // by number
  std::size_t nlabels_ = 0;
  struct LabelSlot {  // labels_ by the address of their text: the fast path of label_id()
    const char* text = nullptr;
    std::size_t size = 0;
    std::uint8_t id = 0;
  };
  std::array<LabelSlot, 64> label_slots_{};
  // Staged encodings (recording side): moved to the chunk in whole lines once kFlushAt
  // bytes wait (the last partial line stays); a record that may need more than
  // kStageRecord bytes bypasses them.
  static constexpr std::size_t kLine = 64, kFlushAt = 4096, kStageRecord = 4096;
  alignas(kLine) std::array<char, kFlushAt + kStageRecord> stage_;
  std::size_t staged_ = 0;
};

// Inline: record() runs this for every record of the simulation.
inline std::uint8_t Codec::label_id(std::string_view s) {
  const LabelSlot& slot = label_slots_[(reinterpret_cast<std::uintptr_t>(s.data()) >> 3) % label_slots_.size()];
  if (slot.text == s.data() && slot.size == s.size()) return slot.id;
  return new_label_id(s);
}

inline void Codec::encode(const TraceRecord& r, Chunk& c) {
  constexpr std::size_t kMaxFixed = 4 + 8 + 2 * 4 + 4 * 8 + 6 * 8 + 8 + 4 + 2 * 16;
  const std::size_t most = kMaxFixed + r.blob.size();
  if (most > kStageRecord) {  // written in place, after what is staged
    flush(c);
    char* const at = c.tail(most);
    c.size += static_cast<std::size_t>(encode_at(at, r) - at);
    ++c.records;
    return;
  }
  char* const at = stage_.data() + staged_;
  staged_ += static_cast<std::size_t>(encode_at(at, r) - at);
  ++c.records;  // before the move, which may throw (bad_alloc): r is staged and counted
  if (staged_ >= kFlushAt) move_staged(c, staged_ / kLine * kLine);
}

inline char* Codec::encode_at(char* const buf, const TraceRecord& r) {
  const std::uint8_t kind = label_id(r.kind), cause = r.cause.empty() ? kEmpty : label_id(r.cause);
  std::uint8_t flags = 0;
  char* p = buf + 4;
  p = put(p, r.t.ns());
  if (r.node != -1) flags |= kNode, p = put(p, r.node);
  if (r.peer != -1) flags |= kPeer, p = put(p, r.peer);
  if (r.a) flags |= kA, p = put(p, r.a);
  if (r.b) flags |= kB, p = put(p, r.b);
  if (r.c) flags |= kC, p = put(p, r.c);
  if (r.d) flags |= kD, p = put(p, r.d);
  const std::uint8_t nv = std::min<std::uint8_t>(r.nv, 6);
  for (std::size_t i = 0; i < nv; ++i) p = put(p, r.v[i]);
  if (r.wall >= 0) flags |= kWall, p = put(p, r.wall);
  if (!r.blob.empty()) flags |= kBlob, p = put(p, static_cast<std::uint32_t>(r.blob.size()));
  if (kind == kInline) p = put(p, r.kind);
  if (cause == kInline) p = put(p, r.cause);
  buf[0] = static_cast<char>(kind);
  buf[1] = static_cast<char>(cause);
  buf[2] = static_cast<char>(flags);
  buf[3] = static_cast<char>(nv);
  if (!r.blob.empty()) std::memcpy(p, r.blob.data(), r.blob.size());
  return p + r.blob.size();
}

// The first n staged bytes to the end of c, the rest to the front of the staging area.
// The chunk is line-aligned and moves come in whole lines, so that each fills cache lines
// with non-temporal stores; after a record written in place the chunk's end is off the
// line (16-byte aligned 1 time in 16: then the stores straddle lines; else plain copies)
// until the chunk is handed over. A move of everything ends with a store fence, so that
// the writer thread, once handed the chunk, reads what was stored.
inline void Codec::move_staged(Chunk& c, std::size_t n) {
  const bool all = n == staged_;
  if (n > 0) {  // a chunk never written to has no memory yet (tail(0) is null)
    char* const d = c.tail(n);
#if defined(__SSE2__)
    const std::size_t lines = reinterpret_cast<std::uintptr_t>(d) % 16 == 0 ? n / kLine * kLine : 0;
    for (std::size_t i = 0; i < lines; i += 16)
      _mm_stream_si128(reinterpret_cast<__m128i*>(d + i), _mm_load_si128(reinterpret_cast<const __m128i*>(stage_.data() + i)));
    std::memcpy(d + lines, stage_.data() + lines, n - lines);
#else
    std::memcpy(d, stage_.data(), n);
#endif
    c.size += n;
    staged_ -= n;
    std::memmove(stage_.data(), stage_.data() + n, staged_);
  }
#if defined(__SSE2__)
  if (all) _mm_sfence();
#endif
}

}  // namespace dmpc::eventlog
