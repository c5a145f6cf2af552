#pragma once
// Close pairs of a point set through a uniform grid (dmpc/core/spatial_hash.hpp), in
// expected O(n) for bounded density instead of all pairs.
//
// scan_pairs(points, close_below) returns
//   min_distance: min over all pairs i < j of (points[i] - points[j]).norm(), the same
//     expression as the all-pairs loop, hence the same bits (a min is exact: the result is
//     one of the pair distances, whichever pairs are visited to find it);
//   close: every pair (i, j), i < j, with that distance < close_below, sorted.
// Points with a non-finite coordinate take part in neither (in the all-pairs loop their
// distances are NaN or infinite, which neither lowers a min nor passes a `<` test).
//
// How it stays exact: cells of side h; a pair is visited when its cells are neighbours
// (|dcx| <= 1 and |dcy| <= 1). Every pair with computed distance <= g = h (1 - 2^-20) is
// visited: the cell indices are bounded by 2^26 (h grows if the extent needs more), so
// their rounding error is below 2^-24 cell, far inside the 2^-20 margin. So the visited
// minimum is the global one whenever it is <= g; otherwise h doubles and the scan is
// repeated, until it is, or until all points lie in one 2 x 2 block of cells, where every
// pair is visited. h starts at max(close_below / (1 - 2^-20), the mean spacing).
#include <span>
#include <utility>
#include <vector>

#include "dmpc/agents/curve.hpp"

namespace dmpc::agents {

struct PairScan {
  double min_distance;                    // +inf when fewer than two finite points
  std::vector<std::pair<int, int>> close; // i < j, sorted
  int passes = 0;                         // grid passes it took (1 unless h had to grow)
};

PairScan scan_pairs(std::span<const Vec2> points, double close_below);

// The all-pairs reference (O(n^2)): the test oracle of scan_pairs.
PairScan scan_pairs_all(std::span<const Vec2> points, double close_below);

}  // namespace dmpc::agents
