#include "dmpc/scenario/placement.hpp"

#include <cmath>
#include <numbers>
#include <string>

#include "dmpc/core/rng.hpp"
#include "dmpc/core/spatial_hash.hpp"

namespace dmpc::study {

namespace {

using agents::Vec2;

// Rejection sampling with a uniform grid of cell = min_separation: a candidate is tested
// only against the robots in its 3 x 3 cells (an any-of test: the order of the visit
// cannot change its answer).
class Sampler {
 public:
  Sampler(double sep, std::uint64_t seed) : sep_(sep), rng_(seed, stream_key("robots.placement")), grid_(sep) {}

  template <class Draw>
  std::vector<Vec2> run(std::size_t count, double area, const char* region, Draw draw) {
    // Densest packing of discs of diameter sep: pi / sqrt(12) of the area (plus a rim of
    // sep/2 around the region, which the discs' centres need not leave).
    const double disc = std::numbers::pi * sep_ * sep_ / 4;
    if (sep_ > 0 && static_cast<double>(count) * disc > area * std::numbers::pi / std::sqrt(12.0))
      throw PlacementError(std::to_string(count) + " robots at a minimum separation of " + std::to_string(sep_) +
                           " m cannot fit in the " + region + " (area " + std::to_string(area) + " m^2)");
    std::vector<Vec2> out;
    out.reserve(count);
    const std::size_t max_rejects = 1000 * count;
    std::size_t rejects = 0;
    while (out.size() < count) {
      const Vec2 p = draw(rng_);
      if (far_enough(p, out)) {
        add(p, out);
      } else if (++rejects > max_rejects) {
        throw PlacementError("placed only " + std::to_string(out.size()) + " of " + std::to_string(count) +
                             " robots at a minimum separation of " + std::to_string(sep_) + " m in the " + region + " after " +
                             std::to_string(max_rejects) + " rejected draws; enlarge the region or lower min_separation_m");
      }
    }
    return out;
  }

 private:
  bool far_enough(const Vec2& p, const std::vector<Vec2>& pts) const {
    if (sep_ <= 0) return true;
    return !grid_.any_near(grid_.cell_of(p.x(), p.y()), [&](std::size_t i) { return (pts[i] - p).norm() < sep_; });
  }
  void add(const Vec2& p, std::vector<Vec2>& pts) {
    if (sep_ > 0) grid_.insert(grid_.cell_of(p.x(), p.y()), pts.size());
    pts.push_back(p);
  }

  double sep_;
  RngStream rng_;
  SpatialHash<std::size_t> grid_;  // cells of min_separation (used only when it is > 0)
};

struct Placer {
  std::size_t n;
  std::vector<Vec2> operator()(const ExplicitPlacement&) const { return {}; }
  std::vector<Vec2> operator()(const LinePlacement& p) const {
    std::vector<Vec2> out;
    // NOTE: the same arithmetic as before placements existed, so that line scenarios keep
    // their golden fingerprints bit for bit.
    for (std::uint32_t k = 0; k < n; ++k) out.emplace_back(p.from.x() + k * p.step.x(), p.from.y() + k * p.step.y());
    return out;
  }
  std::vector<Vec2> operator()(const RingPlacement& p) const {
    std::vector<Vec2> out;
    for (std::size_t k = 0; k < n; ++k) {
      const double a = p.phase + 2 * std::numbers::pi * static_cast<double>(k) / static_cast<double>(n);
      out.emplace_back(p.center.x() + p.radius * std::cos(a), p.center.y() + p.radius * std::sin(a));
    }
    return out;
  }
  std::vector<Vec2> operator()(const GridPlacement& p) const {
    std::vector<Vec2> out;
    for (std::size_t k = 0; k < n; ++k)
      out.emplace_back(p.origin.x() + static_cast<double>(k % p.columns) * p.spacing.x(),
                       p.origin.y() + static_cast<double>(k / p.columns) * p.spacing.y());
    return out;
  }
  std::vector<Vec2> operator()(const BoxPlacement& p) const {
    const Vec2 size = p.hi - p.lo;
    const double area = (size.x() + p.min_separation) * (size.y() + p.min_separation);
    return Sampler(p.min_separation, p.seed).run(n, area, "box", [&](RngStream& r) {
      const double x = r.uniform(p.lo.x(), p.hi.x());
      const double y = r.uniform(p.lo.y(), p.hi.y());
      return Vec2(x, y);
    });
  }
  std::vector<Vec2> operator()(const AnnulusPlacement& p) const {
    const double ro = p.outer + p.min_separation / 2, ri = std::max(0.0, p.inner - p.min_separation / 2);
    const double area = std::numbers::pi * (ro * ro - ri * ri);
    return Sampler(p.min_separation, p.seed).run(n, area, "annulus", [&](RngStream& r) {
      // Uniform by area: radius^2 uniform in [inner^2, outer^2].
      const double rr = std::sqrt(r.uniform(p.inner * p.inner, p.outer * p.outer));
      const double a = r.uniform(0, 2 * std::numbers::pi);
      return Vec2(p.center.x() + rr * std::cos(a), p.center.y() + rr * std::sin(a));
    });
  }
};

}  // namespace

std::vector<agents::Vec2> place(const Placement& p, std::size_t count) { return std::visit(Placer{count}, p); }

}  // namespace dmpc::study
