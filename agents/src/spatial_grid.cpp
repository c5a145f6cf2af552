#include "dmpc/agents/spatial_grid.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <tuple>

namespace dmpc::agents {
namespace {

constexpr double kMargin = 1.0 - 0x1p-20;  // g = h kMargin: the distance every visit covers
constexpr double kMaxCells = 0x1p26;       // cell indices per axis at most (rounding bound)

struct Cell {
  std::int64_t cx, cy;
  std::size_t begin, end;  // range in the sorted point order
};

// One grid pass with cells of side h over the finite points `idx`. Returns false when the
// visited minimum is not proven to be the global one (see the header).
bool grid_pass(std::span<const Vec2> p, const std::vector<int>& idx, double xmin, double ymin, double h,
               double close_below, PairScan& out) {
  struct Keyed {
    std::int64_t cx, cy;
    int i;
  };
  std::vector<Keyed> k;
  k.reserve(idx.size());
  std::int64_t maxc = 0;
  for (const int i : idx) {
    const auto cx = static_cast<std::int64_t>(std::floor((p[static_cast<std::size_t>(i)].x() - xmin) / h));
    const auto cy = static_cast<std::int64_t>(std::floor((p[static_cast<std::size_t>(i)].y() - ymin) / h));
    maxc = std::max({maxc, cx, cy});
    k.push_back({cx, cy, i});
  }
  std::sort(k.begin(), k.end(), [](const Keyed& a, const Keyed& b) {
    return std::tie(a.cx, a.cy, a.i) < std::tie(b.cx, b.cy, b.i);
  });
  std::vector<Cell> cells;
  for (std::size_t s = 0; s < k.size();) {
    std::size_t e = s + 1;
    while (e < k.size() && k[e].cx == k[s].cx && k[e].cy == k[s].cy) ++e;
    cells.push_back({k[s].cx, k[s].cy, s, e});
    s = e;
  }
  const auto find = [&](std::int64_t cx, std::int64_t cy) -> const Cell* {
    const auto it = std::lower_bound(cells.begin(), cells.end(), std::make_pair(cx, cy),
                                     [](const Cell& c, const std::pair<std::int64_t, std::int64_t>& key) {
                                       return std::tie(c.cx, c.cy) < std::tie(key.first, key.second);
                                     });
    return it != cells.end() && it->cx == cx && it->cy == cy ? &*it : nullptr;
  };
  double m = std::numeric_limits<double>::infinity();
  out.close.clear();
  const auto visit = [&](int a, int b) {
    const int i = std::min(a, b), j = std::max(a, b);
    const double d = (p[static_cast<std::size_t>(i)] - p[static_cast<std::size_t>(j)]).norm();
    m = std::min(m, d);
    if (d < close_below) out.close.emplace_back(i, j);
  };
  // Each unordered pair of neighbouring cells once: the cell itself and the four
  // neighbours that come after it in (cx, cy) order.
  static constexpr std::int64_t kForward[4][2] = {{0, 1}, {1, -1}, {1, 0}, {1, 1}};
  for (const Cell& c : cells) {
    for (std::size_t a = c.begin; a < c.end; ++a)
      for (std::size_t b = a + 1; b < c.end; ++b) visit(k[a].i, k[b].i);
    for (const auto& d : kForward) {
      const Cell* o = find(c.cx + d[0], c.cy + d[1]);
      if (o == nullptr) continue;
      for (std::size_t a = c.begin; a < c.end; ++a)
        for (std::size_t b = o->begin; b < o->end; ++b) visit(k[a].i, k[b].i);
    }
  }
  out.min_distance = m;
  // Exact when the minimum lies inside the covered distance, or when every pair was a
  // neighbour pair (all points in cells 0..1 on both axes).
  return m <= h * kMargin || maxc <= 1;
}

}  // namespace

PairScan scan_pairs(std::span<const Vec2> p, double close_below) {
  PairScan out{std::numeric_limits<double>::infinity(), {}, 0};
  std::vector<int> idx;
  idx.reserve(p.size());
  double xmin = std::numeric_limits<double>::infinity(), ymin = xmin, xmax = -xmin, ymax = -xmin;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!std::isfinite(p[i].x()) || !std::isfinite(p[i].y())) continue;
    idx.push_back(static_cast<int>(i));
    xmin = std::min(xmin, p[i].x());
    xmax = std::max(xmax, p[i].x());
    ymin = std::min(ymin, p[i].y());
    ymax = std::max(ymax, p[i].y());
  }
  if (idx.size() < 2) return out;
  const double extent = std::max(xmax - xmin, ymax - ymin);
  if (!std::isfinite(extent)) {
    // NOTE: coordinates near the double range overflow the extent; no grid, all pairs.
    return scan_pairs_all(p, close_below);
  }
  const double count = static_cast<double>(idx.size());
  double h = std::max({close_below / kMargin, std::sqrt((xmax - xmin) * (ymax - ymin) / count), extent / count,
                       extent / kMaxCells});
  if (!(h > 0)) h = 1.0;  // all points coincide (and close_below is 0): any cell will do
  for (;;) {
    ++out.passes;
    if (grid_pass(p, idx, xmin, ymin, h, close_below, out)) break;
    h *= 2;
  }
  std::sort(out.close.begin(), out.close.end());
  return out;
}

PairScan scan_pairs_all(std::span<const Vec2> p, double close_below) {
  PairScan out{std::numeric_limits<double>::infinity(), {}, 1};
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      const double d = (p[i] - p[j]).norm();
      out.min_distance = std::min(out.min_distance, d);
      if (d < close_below) out.close.emplace_back(static_cast<int>(i), static_cast<int>(j));
    }
  return out;
}

}  // namespace dmpc::agents
