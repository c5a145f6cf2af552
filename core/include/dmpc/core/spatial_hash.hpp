#pragma once
// SpatialHash<T>: a uniform grid of square cells over the plane, stored as a hash map from
// a cell to the values placed in it, for "what is near this point" in O(1) per query when
// the density is bounded. The one grid of the tree: the medium's receiver lookup, the
// start-position check, the placement sampler and the agents' pair scan all use it.
//
// Contract:
//   - cell_of(x, y) = (floor(x / cell), floor(y / cell)), each clamped to [-2^30, 2^30]
//     (NaN to -2^30), so that the conversion is defined for any double and two cells never
//     share a key. Clamped points share an edge cell: a query then returns more
//     candidates, never fewer, so callers that filter by their true distance stay exact.
//   - near(c, f) visits the values of the 3 x 3 block of cells around c in a fixed order:
//     dx = -1, 0, 1 (outer), dy = -1, 0, 1 (inner), each cell's values in insertion order
//     (erase keeps the order of the others). Every pair of points within one cell side of
//     each other lies in neighbouring cells, so a query with cell >= the search radius
//     finds all of them.
//   - The map is a lookup table only: nothing iterates over it, so its hash order can never
//     reach a result.
//   - The cell side must be > 0 (and finite) before the first cell_of.
#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <vector>

namespace dmpc {

template <class T>
class SpatialHash {
 public:
  struct Cell {
    std::int64_t x = 0, y = 0;
    bool operator==(const Cell&) const = default;
  };
  static constexpr std::int64_t kLimit = std::int64_t{1} << 30;

  explicit SpatialHash(double cell) : cell_(cell) {}
  double cell_size() const { return cell_; }

  static std::int64_t coord(double v, double cell) {
    const double c = std::floor(v / cell);
    if (!(c > -static_cast<double>(kLimit))) return -kLimit;
    if (!(c < static_cast<double>(kLimit))) return kLimit;
    return static_cast<std::int64_t>(c);
  }
  Cell cell_of(double x, double y) const { return {coord(x, cell_), coord(y, cell_)}; }

  // Room for `cells` occupied cells without rehashing.
  void reserve(std::size_t cells) { cells_.reserve(cells); }
  void insert(Cell c, const T& v) { cells_[key(c)].push_back(v); }
  // Removes the first v in cell c (which must hold it).
  void erase(Cell c, const T& v) {
    auto& in = cells_[key(c)];
    for (auto it = in.begin(); it != in.end(); ++it)
      if (*it == v) {
        in.erase(it);
        return;
      }
  }
  void move(Cell from, Cell to, const T& v) {
    if (from == to) return;
    erase(from, v);
    insert(to, v);
  }

  // Calls f(v) for the values around c (in the order of the contract) until f returns true;
  // returns whether one did.
  template <class F>
  bool any_near(Cell c, F&& f) const {
    for (std::int64_t dx = -1; dx <= 1; ++dx)
      for (std::int64_t dy = -1; dy <= 1; ++dy) {
        const auto it = cells_.find(key({c.x + dx, c.y + dy}));
        if (it == cells_.end()) continue;
        for (const T& v : it->second)
          if (f(v)) return true;
      }
    return false;
  }
  template <class F>
  void near(Cell c, F&& f) const {
    any_near(c, [&](const T& v) {
      f(v);
      return false;
    });
  }

 private:
  // Coordinates within [-2^30 - 1, 2^30 + 1] fit in 32 bits each: the key is exact.
  static std::uint64_t key(Cell c) {
    return (static_cast<std::uint64_t>(c.x) << 32) ^ static_cast<std::uint32_t>(c.y);
  }

  double cell_;
  std::unordered_map<std::uint64_t, std::vector<T>> cells_;  // lookup only; never iterated
};

}  // namespace dmpc
