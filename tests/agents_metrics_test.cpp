// Tests of the metrics that scale: the grid pair scan against all pairs, run metrics
// against the all-pairs definition, components against BFS, and the sparse lambda_2
// against a dense eigendecomposition.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <numbers>
#include <queue>
#include <set>

#include "dmpc/agents/comm_graph.hpp"
#include "dmpc/agents/metrics.hpp"
#include "dmpc/agents/spatial_grid.hpp"
#include "dmpc/core/rng.hpp"

using namespace dmpc;
using namespace dmpc::agents;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::vector<Vec2> uniform_square(RngStream& g, int n, double side) {
  std::vector<Vec2> p;
  for (int i = 0; i < n; ++i) p.emplace_back(g.uniform(0, side), g.uniform(0, side));
  return p;
}

// Exact equality, including the bits of the minimum (EXPECT_EQ on doubles is exact).
void expect_same_scan(const std::vector<Vec2>& p, double close_below, const std::string& what) {
  const PairScan grid = scan_pairs(p, close_below);
  const PairScan all = scan_pairs_all(p, close_below);
  EXPECT_EQ(grid.min_distance, all.min_distance) << what;
  EXPECT_EQ(grid.close, all.close) << what;
}

}  // namespace

TEST(ScanPairs, GridEqualsAllPairsOnRandomLayoutsOfSeveralSizesAndDensities) {
  RngStream g(7, stream_key("test.scan.uniform"));
  for (const int n : {2, 3, 5, 17, 100, 400, 1500})
    for (const double side : {0.5, 3.0, 40.0, 1e4})
      for (const double close : {0.0, 0.6, 2.0}) expect_same_scan(uniform_square(g, n, side), close,
                                                                  "n=" + std::to_string(n) + " side=" + std::to_string(side));
}

TEST(ScanPairs, GridEqualsAllPairsOnLinesClustersAndRings) {
  RngStream g(8, stream_key("test.scan.shapes"));
  std::vector<Vec2> line, clusters, rings;
  for (int i = 0; i < 300; ++i) line.emplace_back(4.0, -2.45 + 0.7 * i);  // the paper's start, long
  for (int c = 0; c < 5; ++c)
    for (int i = 0; i < 60; ++i) clusters.emplace_back(1000.0 * c + g.uniform(0, 1), g.uniform(0, 1) - 500.0 * c);
  const double R = 1000 * 0.8 / (4 * std::numbers::pi);
  for (int i = 0; i < 500; ++i) {
    const double a = 2 * std::numbers::pi * i / 500;
    rings.emplace_back((R - 0.4) * std::cos(a), (R - 0.4) * std::sin(a));
    rings.emplace_back((R + 0.4) * std::cos(a + std::numbers::pi / 500), (R + 0.4) * std::sin(a + std::numbers::pi / 500));
  }
  for (const double close : {0.0, 0.6, 0.7, 1.0}) {
    expect_same_scan(line, close, "line");
    expect_same_scan(clusters, close, "clusters");
    expect_same_scan(rings, close, "rings");
  }
}

TEST(ScanPairs, TiesAndDistancesExactlyAtTheThresholdAreHandledAsAllPairsDoes) {
  // A lattice of spacing 0.5 (exact in binary): every neighbour distance is exactly 0.5,
  // many pairs tie for the minimum, and with the threshold 0.5 none is "close" (d < 0.5 is
  // false), with 0.5000000000000001 all lattice neighbours are. Duplicated points tie at 0.
  std::vector<Vec2> lattice;
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 30; ++j) lattice.emplace_back(0.5 * i - 3, 0.5 * j + 1);
  const PairScan at = scan_pairs(lattice, 0.5);
  EXPECT_EQ(at.min_distance, 0.5);
  EXPECT_TRUE(at.close.empty());
  expect_same_scan(lattice, 0.5, "lattice at threshold");
  expect_same_scan(lattice, std::nextafter(0.5, 1.0), "lattice just above");
  EXPECT_EQ(scan_pairs(lattice, std::nextafter(0.5, 1.0)).close.size(), 2u * 30 * 29);
  // The 2 r test of the run metrics at exactly 2 r = 0.6.
  const std::vector<Vec2> pair{{0, 0}, {0.6, 0}};
  EXPECT_TRUE(scan_pairs(pair, 2 * 0.3).close.empty());
  auto dup = lattice;
  dup.push_back(lattice[17]);
  dup.push_back(lattice[17]);
  EXPECT_EQ(scan_pairs(dup, 0.1).min_distance, 0.0);
  expect_same_scan(dup, 0.1, "duplicates");
  const std::vector<Vec2> same(50, Vec2(2.5, -1.0));
  expect_same_scan(same, 0.0, "all coincide, threshold 0");
  expect_same_scan(same, 1.0, "all coincide");
}

TEST(ScanPairs, SparseOutliersGrowTheCellsUntilTheMinimumIsProven) {
  // Two points 1000 m apart and a threshold of 0.6: the first cells do not cover the pair,
  // so the cells must grow; the answer is still the one pair distance.
  const std::vector<Vec2> far{{0, 0}, {1000, 0}};
  const PairScan s = scan_pairs(far, 0.6);
  EXPECT_EQ(s.min_distance, 1000.0);
  EXPECT_GT(s.passes, 1);
  RngStream g(9, stream_key("test.scan.outliers"));
  auto p = uniform_square(g, 50, 1.0);
  for (auto& x : p) x *= 1e-3;
  p.emplace_back(5e3, -7e3);
  p.emplace_back(-9e3, 2e3);
  expect_same_scan(p, 0.6, "dense blob and far outliers");
}

TEST(ScanPairs, NonFinitePointsAreIgnoredAsAllPairsIgnoresThem) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Vec2> p{{0, 0}, {nan, 1}, {0.3, 0.4}, {kInf, 0}, {-kInf, 3}, {2, 2}};
  expect_same_scan(p, 0.6, "non-finite");
  EXPECT_EQ(scan_pairs(p, 0.6).min_distance, 0.5);
  const std::vector<Vec2> one{{1, 1}, {nan, nan}};
  EXPECT_EQ(scan_pairs(one, 0.6).min_distance, kInf);
  const std::vector<Vec2> huge{{-1e308, 0}, {1e308, 0}, {1e308, 0.25}};
  expect_same_scan(huge, 0.6, "extent overflows");
}

TEST(RunMetrics, SafetyMetricsEqualTheAllPairsDefinitionBitForBit) {
  // The definition (metrics.hpp): min over steps and pairs of |x_i - x_j|; a pair collides
  // when it ever comes closer than 2 r, counted once; the first collision is the time of
  // the first step with one. Random walks that cross each other give collisions.
  RngStream g(10, stream_key("test.metrics.walk"));
  for (const int n : {1, 2, 9, 120}) {
    const int steps = 40;
    const double r = 0.3;
    std::vector<StateRecord> s;
    auto x = uniform_square(g, n, std::sqrt(n) * 0.9);
    for (int k = 0; k < steps; ++k) {
      for (int i = 0; i < n; ++i) {
        x[static_cast<std::size_t>(i)] += Vec2(g.uniform(-0.1, 0.1), g.uniform(-0.1, 0.1));
        s.push_back({0.1 * k, i, x[static_cast<std::size_t>(i)], Vec2(0.5, 0.5), 0.0});
      }
    }
    double md = kInf, first = -1;
    std::set<std::pair<int, int>> pairs;
    for (int k = 0; k < steps; ++k)
      for (int i = 0; i < n; ++i)
        for (int j = i + 1; j < n; ++j) {
          const double d = (s[static_cast<std::size_t>(k * n + i)].x - s[static_cast<std::size_t>(k * n + j)].x).norm();
          md = std::min(md, d);
          // the step's time as the log gives it: t_ns / 1e9
          if (d < 2 * r && pairs.insert({i, j}).second && first < 0) first = static_cast<double>(100'000'000LL * k) / 1e9;
        }
    const RunMetrics m = compute_metrics(s, n, r);
    EXPECT_EQ(m.min_distance, md) << n;
    EXPECT_EQ(m.collisions, static_cast<int>(pairs.size())) << n;
    EXPECT_EQ(m.first_collision_t, first) << n;
    if (n == 120) EXPECT_GT(m.collisions, 0) << "the layout is meant to collide";
  }
}

TEST(RunMetrics, ConvergenceAndFirstCollisionTimesAreTheLoggedStepTimes) {
  // The records' t is t_ns * 1e-9 (Time::seconds()): 4.1000000000000005 at 4.1 s. The
  // metrics give the step's time as the log does, t_ns / 1e9: 4.1.
  const int n = 2, steps = 61;
  std::vector<StateRecord> s;
  for (int k = 0; k < steps; ++k) {
    const double t = static_cast<double>(100'000'000LL * k) * 1e-9;
    const double phi = k <= 40 ? 1.0 : 0.0;  // a violation until step 40: converged at step 41
    const Vec2 a(0, 0), b(k == 41 ? 0.1 : 5.0, 0);  // one close pass at step 41
    s.push_back({t, 0, a, Vec2(0.5, 0.5), phi});
    s.push_back({t, 1, b, Vec2(0.5, 0.5), k <= 27 ? 1.0 : 0.0});
  }
  ASSERT_NE(static_cast<double>(4'100'000'000LL) * 1e-9, 4.1) << "the case this test is about";
  const RunMetrics m = compute_metrics(s, n, 0.3);
  EXPECT_EQ(m.convergence_time, 4.1);
  EXPECT_EQ(m.first_collision_t, 4.1);
  ASSERT_EQ(m.robot_convergence_time.size(), 2u);
  EXPECT_EQ(m.robot_convergence_time[0], 4.1);
  EXPECT_EQ(m.robot_convergence_time[1], 2.8);
  EXPECT_NEAR(m.angular_window, 6.0, 1e-12) << "the last 10 s of a 6-s run: all of it";
  EXPECT_NEAR(compute_metrics(s, n, 0.3, 0.05, 2.0).angular_window, 2.0, 1e-12) << "a 2-s window";
}

TEST(RunMetrics, FromEachRobotsStatesEqualFromTheInterleavedStatesBitForBit) {
  // The run computes the metrics from each robot's own states, without interleaving them:
  // every metric must be the same bits as from the interleaved vector. Random walks about
  // a unit circle (phi = |x| - 1) that converge, cross and turn, over 200 steps.
  RngStream g(11, stream_key("test.metrics.per_robot"));
  for (const int n : {1, 3, 40}) {
    const int steps = 200;
    std::vector<std::vector<StateRecord>> per(static_cast<std::size_t>(n));
    std::vector<StateRecord> interleaved;
    auto x = uniform_square(g, n, 3.0);
    for (int k = 0; k < steps; ++k)
      for (int i = 0; i < n; ++i) {
        Vec2& xi = x[static_cast<std::size_t>(i)];
        xi += Vec2(g.uniform(-0.05, 0.05), g.uniform(-0.05, 0.05)) + 0.02 * Vec2(-xi.y(), xi.x()) - 0.05 * (xi.norm() - 1) * xi;
        const StateRecord r{0.1 * k, i, xi, Vec2(0.5, 0.5), xi.norm() - 1};
        per[static_cast<std::size_t>(i)].push_back(r);
        interleaved.push_back(r);
      }
    std::vector<const std::vector<StateRecord>*> ptrs;
    for (const auto& v : per) ptrs.push_back(&v);
    const RunMetrics a = compute_metrics(interleaved, n, 0.1);
    const RunMetrics b = compute_metrics(ptrs, 0.1);
    EXPECT_EQ(a.min_distance, b.min_distance) << n;
    EXPECT_EQ(a.collisions, b.collisions) << n;
    EXPECT_EQ(a.first_collision_t, b.first_collision_t) << n;
    EXPECT_EQ(a.final_max_abs_phi, b.final_max_abs_phi) << n;
    EXPECT_EQ(a.convergence_time, b.convergence_time) << n;
    EXPECT_EQ(a.robot_convergence_time, b.robot_convergence_time) << n;
    EXPECT_EQ(a.angular_speed, b.angular_speed) << n;
    EXPECT_NE(a.angular_speed, std::vector<double>(static_cast<std::size_t>(n), 0.0)) << "the walks turn";
    // A robot with a step missing: no metrics, as from an interleaved vector that does
    // not divide into steps.
    if (n > 1) {
      per.back().pop_back();
      EXPECT_EQ(compute_metrics(ptrs, 0.1).robot_convergence_time.size(), 0u) << n;
    }
  }
}

namespace {

std::vector<GraphEdge> random_geometric(RngStream& g, int n, double side, double range) {
  const auto p = uniform_square(g, n, side);
  return scan_pairs(p, range).close;
}

// BFS labels (smallest node of each component, since BFS starts from the smallest unseen).
std::vector<int> bfs_labels(int n, const std::vector<GraphEdge>& e) {
  std::vector<std::vector<int>> adj(static_cast<std::size_t>(n));
  for (const auto& [a, b] : e) {
    adj[static_cast<std::size_t>(a)].push_back(b);
    adj[static_cast<std::size_t>(b)].push_back(a);
  }
  std::vector<int> label(static_cast<std::size_t>(n), -1);
  for (int s = 0; s < n; ++s) {
    if (label[static_cast<std::size_t>(s)] >= 0) continue;
    std::queue<int> q;
    q.push(s);
    label[static_cast<std::size_t>(s)] = s;
    while (!q.empty()) {
      const int u = q.front();
      q.pop();
      for (const int v : adj[static_cast<std::size_t>(u)])
        if (label[static_cast<std::size_t>(v)] < 0) {
          label[static_cast<std::size_t>(v)] = s;
          q.push(v);
        }
    }
  }
  return label;
}

Eigen::MatrixXd dense_laplacian(int n, const std::vector<GraphEdge>& e) {
  Eigen::MatrixXd L = Eigen::MatrixXd::Zero(n, n);
  std::set<GraphEdge> seen;
  for (const auto& [a, b] : e) {
    if (a == b || !seen.insert({std::min(a, b), std::max(a, b)}).second) continue;
    L(a, b) = L(b, a) = -1;
    L(a, a) += 1;
    L(b, b) += 1;
  }
  return L;
}

}  // namespace

TEST(CommGraph, ComponentsMatchBreadthFirstSearchOnRandomGraphs) {
  RngStream g(11, stream_key("test.graph.components"));
  for (const int n : {1, 2, 10, 200, 1000})
    for (const double side : {0.5, 5.0, 30.0}) {
      auto e = random_geometric(g, n, side * std::sqrt(n / 100.0 + 0.01), 1.0);
      const auto ref = bfs_labels(n, e);
      EXPECT_EQ(component_labels(n, e), ref);
      std::set<int> distinct(ref.begin(), ref.end());
      EXPECT_EQ(component_count(n, e), static_cast<int>(distinct.size()));
      // Order, direction and duplicates of edges do not matter.
      std::vector<GraphEdge> shuffled;
      for (auto it = e.rbegin(); it != e.rend(); ++it) shuffled.emplace_back(it->second, it->first);
      if (!e.empty()) shuffled.push_back(e.front());
      EXPECT_EQ(component_labels(n, shuffled), ref);
    }
  EXPECT_THROW(component_labels(3, std::vector<GraphEdge>{{0, 3}}), std::invalid_argument);
}

TEST(CommGraph, SparseLambda2EqualsTheDenseEigenvalueWithinTheDerivedTolerance) {
  // Lanczos stops when the Ritz residual is <= rel_tol ||L||_inf, which bounds the distance
  // of the returned value to an eigenvalue of L (Bauer-Fike for symmetric matrices); the
  // dense solver's own error is O(n eps ||L||). Tolerance: the sum, with a factor 100 on
  // the rounding term. A disconnected graph gives exactly 0.
  RngStream g(12, stream_key("test.graph.lambda2"));
  const double rel_tol = 1e-10;
  const auto check = [&](int n, const std::vector<GraphEdge>& e, const std::string& what) {
    const Eigen::MatrixXd L = dense_laplacian(n, e);
    const Eigen::VectorXd ev = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(L, Eigen::EigenvaluesOnly).eigenvalues();
    const auto lc = algebraic_connectivity(n, e, rel_tol);
    const double norm_inf = L.cwiseAbs().rowwise().sum().maxCoeff();
    if (component_count(n, e) > 1) {
      EXPECT_EQ(lc.lambda2, 0.0) << what;
      EXPECT_LT(ev[1], 100 * n * 1e-16 * norm_inf) << what << ": dense lambda_2 of a disconnected graph";
      return;
    }
    const double tol = rel_tol * norm_inf + 100 * n * std::numeric_limits<double>::epsilon() * norm_inf;
    EXPECT_NEAR(lc.lambda2, ev[1], tol) << what << " (" << lc.steps << " Lanczos steps)";
    EXPECT_GT(lc.lambda2, 0.0) << what;
  };
  for (const int n : {2, 3, 12, 60, 250})
    for (const double side : {0.7, 2.0, 6.0}) {
      const double s = side * std::sqrt(n / 60.0);
      check(n, random_geometric(g, n, s, 1.0), "geometric n=" + std::to_string(n) + " side=" + std::to_string(s));
    }
  // Structured graphs with known spectra: path (lambda_2 = 2 - 2 cos(pi/n)), ring (double
  // lambda_2 = 2 - 2 cos(2 pi/n)), complete (n), star (1); the swarm's two staggered rings.
  for (const int n : {5, 100, 400}) {
    std::vector<GraphEdge> path, ring, complete, star, ladder;
    for (int i = 0; i + 1 < n; ++i) path.emplace_back(i, i + 1);
    ring = path;
    ring.emplace_back(n - 1, 0);
    for (int i = 0; i < std::min(n, 100); ++i)
      for (int j = i + 1; j < std::min(n, 100); ++j) complete.emplace_back(i, j);
    for (int i = 1; i < n; ++i) star.emplace_back(0, i);
    for (int i = 0; i < n / 2; ++i) {
      const int a = 2 * i, b = 2 * i + 1, a2 = (2 * i + 2) % (n - n % 2), b2 = (2 * i + 3) % (n - n % 2);
      ladder.insert(ladder.end(), {{a, b}, {a, a2}, {b, b2}, {b, a2}});
    }
    check(n, path, "path " + std::to_string(n));
    check(n, ring, "ring " + std::to_string(n));
    check(std::min(n, 100), complete, "complete");
    check(n, star, "star " + std::to_string(n));
    check(n - n % 2, ladder, "staggered rings " + std::to_string(n));
    EXPECT_NEAR(algebraic_connectivity(n, path).lambda2, 2 - 2 * std::cos(std::numbers::pi / n), 1e-9);
  }
  check(6, {{0, 1}, {1, 2}, {3, 4}}, "disconnected");
  EXPECT_EQ(algebraic_connectivity(1, {}).lambda2, 0.0);
}
