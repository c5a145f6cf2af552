#include "codec.hpp"

namespace dmpc::eventlog {

char* Chunk::tail(std::size_t n) {
  if (size + n > capacity) {
    const std::size_t cap = std::max(size + n, std::max<std::size_t>(2 * capacity, kBytes + kSlack));
    std::unique_ptr<char[], Free> grown(static_cast<char*>(::operator new[](cap, kAlign)));
    if (size) std::memcpy(grown.get(), bytes.get(), size);
    bytes = std::move(grown);
    capacity = cap;
  }
  return bytes.get() + size;
}

// A label not in its address slot: found in the table by address, or numbered; kInline
// once the table is full.
std::uint8_t Codec::new_label_id(std::string_view s) {
  LabelSlot& slot = label_slots_[(reinterpret_cast<std::uintptr_t>(s.data()) >> 3) % label_slots_.size()];
  std::uint8_t id = kInline;
  for (std::size_t i = 0; i < nlabels_ && id == kInline; ++i)
    if (labels_[i].data() == s.data() && labels_[i].size() == s.size()) id = static_cast<std::uint8_t>(i);
  if (id == kInline && nlabels_ < kLabels) {
    labels_[nlabels_] = s;
    id = static_cast<std::uint8_t>(nlabels_++);
  }
  if (id != kInline) slot = {s.data(), s.size(), id};
  return id;
}

const char* Codec::decode(const char* p, TraceRecord& r, LabelIds& ids) const {
  const auto kind = static_cast<std::uint8_t>(p[0]), cause = static_cast<std::uint8_t>(p[1]);
  ids = {kind, cause};
  const auto flags = static_cast<std::uint8_t>(p[2]);
  // Every field is set (no TraceRecord{} first: this runs for every record).
  static_assert(sizeof(TraceRecord) == 160, "a TraceRecord field was added: decode() must set it");
  r.nv = static_cast<std::uint8_t>(p[3]);
  p += 4;
  std::int64_t t = 0;
  p = get(p, t);
  r.t = Time::from_ns(t);
  r.node = r.peer = -1;
  r.a = r.b = r.c = r.d = 0;
  if (flags & kNode) p = get(p, r.node);
  if (flags & kPeer) p = get(p, r.peer);
  if (flags & kA) p = get(p, r.a);
  if (flags & kB) p = get(p, r.b);
  if (flags & kC) p = get(p, r.c);
  if (flags & kD) p = get(p, r.d);
  for (std::size_t i = 0; i < r.v.size(); ++i) r.v[i] = 0;
  for (std::size_t i = 0; i < r.nv; ++i) p = get(p, r.v[i]);
  r.wall = -1;
  if (flags & kWall) p = get(p, r.wall);
  std::uint32_t blob = 0;
  if (flags & kBlob) p = get(p, blob);
  if (kind == kInline) p = get(p, r.kind); else r.kind = labels_[kind];
  r.cause = {};
  if (cause == kInline) p = get(p, r.cause); else if (cause != kEmpty) r.cause = labels_[cause];
  r.blob = std::string_view(p, blob);
  return p + blob;
}

}  // namespace dmpc::eventlog
