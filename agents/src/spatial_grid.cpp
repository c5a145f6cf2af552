#include "dmpc/agents/spatial_grid.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "dmpc/core/spatial_hash.hpp"

namespace dmpc::agents {
namespace {

constexpr double kMargin = 1.0 - 0x1p-20;  // g = h kMargin: the distance every visit covers
constexpr double kMaxCells = 0x1p26;       // cell indices per axis at most (rounding bound)

// One grid pass with cells of side h over the finite points `idx` (in increasing index
// order): each point is checked against the points before it in its 3 x 3 cells, then
// added, so every pair in neighbouring cells is visited once. Returns false when the
// visited minimum is not proven to be the global one (see the header).
bool grid_pass(std::span<const Vec2> p, const std::vector<int>& idx, double xmin, double ymin, double h,
               double close_below, PairScan& out) {
  SpatialHash<int> grid(h);  // cell indices <= kMaxCells: never clamped
  grid.reserve(idx.size());
  std::int64_t maxc = 0;
  double m = std::numeric_limits<double>::infinity();
  out.close.clear();
  for (const int j : idx) {
    const Vec2& q = p[static_cast<std::size_t>(j)];
    const auto c = grid.cell_of(q.x() - xmin, q.y() - ymin);
    maxc = std::max({maxc, c.x, c.y});
    grid.near(c, [&](int i) {  // i < j
      const double d = (p[static_cast<std::size_t>(i)] - q).norm();
      m = std::min(m, d);
      if (d < close_below) out.close.emplace_back(i, j);
    });
    grid.insert(c, j);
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
