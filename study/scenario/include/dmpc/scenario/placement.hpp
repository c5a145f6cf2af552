#pragma once
// Initial placements of a robot team: where robot i starts. A placement is a typed value
// (one struct per kind) and place() is a pure function of it and the robot count.
//
// Random placements (uniform in a box or an annulus, with a minimum separation) draw from
// their own keyed stream, RngStream(seed, stream_key("robots.placement")), so they depend
// only on their own seed: never on the network's draws, and the network's draws never on
// them (docs/SCENARIOS.md, "Placements": common random numbers either way).
#include <cstdint>
#include <stdexcept>
#include <variant>
#include <vector>

#include "dmpc/agents/curve.hpp"

namespace dmpc::study {

// Start positions listed one by one.
struct ExplicitPlacement {};
// from + k step, k = 0..count-1 (the paper's line).
struct LinePlacement {
  agents::Vec2 from = agents::Vec2::Zero(), step = agents::Vec2::Zero();
};
// Evenly on a circle, robot k at angle phase + 2 pi k / count.
struct RingPlacement {
  agents::Vec2 center = agents::Vec2::Zero();
  double radius = 1, phase = 0;
};
// Row-major: robot k at origin + (k mod columns) spacing.x e_x + (k div columns) spacing.y e_y.
struct GridPlacement {
  agents::Vec2 origin = agents::Vec2::Zero(), spacing = agents::Vec2::Zero();
  std::uint32_t columns = 1;
};
// Uniform in the box [lo, hi], every pair at least min_separation apart.
struct BoxPlacement {
  agents::Vec2 lo = agents::Vec2::Zero(), hi = agents::Vec2::Zero();
  double min_separation = 0;
  std::uint64_t seed = 0;
};
// Uniform (by area) in inner <= |p - center| <= outer, every pair at least min_separation apart.
struct AnnulusPlacement {
  agents::Vec2 center = agents::Vec2::Zero();
  double inner = 0, outer = 1, min_separation = 0;
  std::uint64_t seed = 0;
};
using Placement = std::variant<ExplicitPlacement, LinePlacement, RingPlacement, GridPlacement, BoxPlacement, AnnulusPlacement>;

// Thrown when a random placement cannot reach its minimum separation.
class PlacementError : public std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The positions of `count` robots. Random kinds sample by rejection (a uniform grid of
// cell = min_separation finds the close pairs, so a placement costs O(count) draws when
// the region is far from full); they refuse, with PlacementError, a region that cannot
// hold `count` discs of diameter min_separation at the densest packing (pi/sqrt(12)), and
// give up after 1000 rejected draws per robot. ExplicitPlacement returns nothing.
std::vector<agents::Vec2> place(const Placement& p, std::size_t count);

}  // namespace dmpc::study
