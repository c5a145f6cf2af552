#include "dmpc/core/trace_kinds.hpp"

#include <cstring>

namespace dmpc::trace {

namespace {
bool same_double(double x, double y) { return std::bit_cast<std::uint64_t>(x) == std::bit_cast<std::uint64_t>(y); }
}  // namespace

bool same_bits(const TraceRecord& x, const TraceRecord& y) {
  if (x.t != y.t || x.kind != y.kind || x.node != y.node || x.peer != y.peer || x.a != y.a || x.b != y.b || x.c != y.c ||
      x.d != y.d || x.cause != y.cause || x.nv != y.nv || !same_double(x.wall, y.wall))
    return false;
  for (std::size_t i = 0; i < x.nv && i < x.v.size(); ++i)
    if (!same_double(x.v[i], y.v[i])) return false;
  return x.blob.size() == y.blob.size() && (x.blob.data() == y.blob.data() || x.blob == y.blob);
}

}  // namespace dmpc::trace
