// Tests of the solvers, ADMM general consensus, the controller and the ideal team loop.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>

#include "dmpc/agents/controller.hpp"
#include "dmpc/agents/metrics.hpp"
#include "dmpc/agents/solver.hpp"
#include "dmpc/agents/team.hpp"
#include "dmpc/core/rng.hpp"

using namespace dmpc;
using namespace dmpc::agents;

namespace {
std::unique_ptr<Curve> quartic() { return CurveRegistry::instance().make("quartic", {}); }

// A random local problem with 0..6 neighbours placed 0.6..1.0 m away (inside the range
// delta = 1 m, outside the collision distance 2r = 0.6 m), random duals and consensus
// targets. Closer neighbours make the problem non-convex enough to have several local
// optima, where two correct solvers may legitimately disagree (see docs/MODEL.md).
Problem random_problem(RngStream& r, const Curve& c, int neighbours) {
  Problem p;
  p.curve = &c;
  const double ang0 = r.uniform(0, 2 * M_PI), rad0 = r.uniform(1.0, 3.5);
  const Vec2 xi(rad0 * std::cos(ang0), rad0 * std::sin(ang0));
  for (int j = 0; j <= neighbours; ++j) {
    Problem::Agent a;
    a.id = j;
    a.regularize = j == 0;
    a.admm = true;
    if (j == 0) a.x0 = xi;
    else {
      const double ang = r.uniform(0, 2 * M_PI), d = r.uniform(0.6, 1.0);
      a.x0 = xi + d * Vec2(std::cos(ang), std::sin(ang));
      p.pairs.push_back({0, j, p.weights.eta3});
    }
    a.y = {r.uniform(-0.5, 0.5), r.uniform(-0.5, 0.5)};
    a.z = {r.uniform(-1, 1), r.uniform(-1, 1)};
    p.agents.push_back(a);
  }
  return p;
}
}  // namespace

// Is theta a strict local minimum of p? KKT holds and the Hessian restricted to the
// variables not at a bound is positive definite.
bool strict_local_minimum(const Problem& p, const Eigen::VectorXd& theta) {
  ProblemWorkspace ws;
  Eigen::VectorXd g;
  Eigen::MatrixXd H;
  evaluate(p, ws, theta, 2, &g, &H);
  if (projected_gradient_norm(theta, g, p.theta_max) > 1e-8) return false;
  std::vector<int> fr;
  for (int i = 0; i < p.n(); ++i)
    if (std::abs(theta[i]) < p.theta_max - 1e-7) fr.push_back(i);
  Eigen::MatrixXd Hf(fr.size(), fr.size());
  for (std::size_t a = 0; a < fr.size(); ++a)
    for (std::size_t b = 0; b < fr.size(); ++b) Hf(a, b) = H(fr[a], fr[b]);
  return fr.empty() || Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Hf).eigenvalues().minCoeff() > 0;
}

TEST(Solvers, NewtonAndIpoptReachTheSameOptimumOn240RandomLocalProblems) {
  // Expectation: both backends return status optimal from the same start (theta = z) and
  // the same theta within 1e-6 (inf-norm). The local problem is not convex (the repulsion
  // term), so two correct solvers may end in different local minima; such a case is only
  // accepted if both points are verified strict local minima with different costs, and it
  // must be rare: at most 5 of 240, i.e. agreement on at least 235 problems.
  auto q = quartic();
  RngStream r(11, stream_key("test.solver.agree"));
  auto newton = make_solver("newton");
  auto ipopt = make_solver("ipopt");
  int at_bound = 0, agree = 0, distinct_minima = 0;
  for (int t = 0; t < 240; ++t) {
    const Problem p = random_problem(r, *q, t % 7);
    Eigen::VectorXd a(p.n()), b(p.n());
    for (std::size_t k = 0; k < p.agents.size(); ++k) a.segment<2>(2 * static_cast<Eigen::Index>(k)) = p.agents[k].z;
    b = a;
    // Unrelated problems: no warm start carries over (warm starts are for the same problem
    // with new ADMM data, tested separately below).
    newton->reset();
    ipopt->reset();
    newton->setup(p);
    ipopt->setup(p);
    const SolveResult ra = newton->solve(p, a);
    const SolveResult rb = ipopt->solve(p, b);
    ASSERT_TRUE(ra.ok()) << "newton: " << to_string(ra.status) << " on problem " << t;
    ASSERT_TRUE(rb.ok()) << "ipopt: " << to_string(rb.status) << " on problem " << t;
    EXPECT_LT(ra.kkt, 1e-8);
    EXPECT_LT(rb.kkt, 1e-6);
    const double diff = (a - b).cwiseAbs().maxCoeff();
    if (diff < 1e-6) {
      ++agree;
    } else {
      ++distinct_minima;
      EXPECT_TRUE(strict_local_minimum(p, a) && strict_local_minimum(p, b))
          << "problem " << t << ": the solutions differ by " << diff << " but are not both local minima";
      EXPECT_GT(std::abs(ra.cost - rb.cost), 1e-8) << "problem " << t << ": same cost, different point";
    }
    at_bound += (a.cwiseAbs().array() > 1 - 1e-9).any();
  }
  EXPECT_GE(agree, 235);
  EXPECT_LE(distinct_minima, 5);
  // The sample must exercise active bounds, or it says nothing about the box handling.
  EXPECT_GT(at_bound, 10);
  std::printf("agreement on %d of 240 problems; %d pairs of distinct local minima; %d with active bounds\n", agree,
              distinct_minima, at_bound);
}

TEST(Solvers, WarmStartedIpoptSolvesASequenceOfAdmmProblemsLikeNewton) {
  // The ADMM use: the same problem with new y and z each iteration, solved from the last
  // solution (Ipopt also from its last bound multipliers). Expectation: both agree within
  // 1e-6 on every step, and warm-started Ipopt needs fewer iterations than from cold.
  auto q = quartic();
  RngStream r(12, stream_key("test.solver.warm"));
  Problem p = random_problem(r, *q, 3);
  auto newton = make_solver("newton");
  auto ipopt = make_solver("ipopt");
  auto cold = make_solver("ipopt");
  Eigen::VectorXd a = Eigen::VectorXd::Constant(p.n(), 0.5), b = a;
  int warm_iters = 0, cold_iters = 0;
  for (int k = 0; k < 20; ++k) {
    for (auto& ag : p.agents) {
      ag.y += Vec2(r.uniform(-0.05, 0.05), r.uniform(-0.05, 0.05));
      ag.z += Vec2(r.uniform(-0.05, 0.05), r.uniform(-0.05, 0.05));
    }
    ASSERT_TRUE(newton->solve(p, a).ok());
    const SolveResult rb = ipopt->solve(p, b);
    ASSERT_TRUE(rb.ok());
    EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-6) << "step " << k;
    Eigen::VectorXd c = Eigen::VectorXd::Constant(p.n(), 0.5);
    cold->reset();
    const SolveResult rc = cold->solve(p, c);
    ASSERT_TRUE(rc.ok());
    if (k > 0) {
      warm_iters += rb.iterations;
      cold_iters += rc.iterations;
    }
  }
  EXPECT_LT(warm_iters, cold_iters);
}

TEST(Admm, ZUpdateIsTheAverageOfCopiesPlusScaledDuals) {
  // z = ((t_i + y_i/rho) + (t_1 + y_1/rho) + (t_2 + y_2/rho)) / 3 with rho = 4:
  // t = (1,0), (0,1), (2,2); y = (4,0), (0,-4), (0,0) -> ((2,0) + (0,0) + (2,2)) / 3.
  const std::vector<Contribution> c{{1, {0, 1}, {0, -4}}, {2, {2, 2}, {0, 0}}};
  const Vec2 z = z_update({1, 0}, {4, 0}, c, 4.0);
  EXPECT_NEAR(z.x(), 4.0 / 3, 1e-15);
  EXPECT_NEAR(z.y(), 2.0 / 3, 1e-15);
}

TEST(Admm, GeneralConsensusConvergesToTheCentralizedOptimumOfAConvexProblem) {
  // Convex test problem: agent i holds copies x_ij of the variables of j in N_i u {i} and
  // f_i = sum_j 1/2 |x_ij - a_ij|^2 (closed-form x-update). The centralised optimum of
  // sum_i f_i subject to x_ij = x_j is x_j* = mean over the holders i of a_ij. With a
  // line graph of 5 agents, rho = 1 and 300 iterations the error must fall below 1e-9
  // (ADMM converges linearly on strongly convex quadratics).
  const int n = 5;
  const double rho = 1.0;
  std::vector<std::vector<int>> nb(n);
  for (int i = 0; i < n; ++i) {
    if (i > 0) nb[i].push_back(i - 1);
    if (i + 1 < n) nb[i].push_back(i + 1);
  }
  RngStream r(5, stream_key("test.admm.convex"));
  std::vector<std::map<int, Vec2>> a(n);
  std::vector<PairMap> st(n);
  for (int i = 0; i < n; ++i) {
    a[i][i] = {r.uniform(-3, 3), r.uniform(-3, 3)};
    st[i][i] = {};
    for (int j : nb[i]) {
      a[i][j] = {r.uniform(-3, 3), r.uniform(-3, 3)};
      st[i][j] = {};
    }
  }
  for (int it = 0; it < 300; ++it) {
    for (int i = 0; i < n; ++i)  // x-update: argmin 1/2|x - a|^2 + y.(x - z) + rho/2 |x - z|^2
      for (auto& [j, p] : st[i]) p.theta = (a[i][j] - p.y + rho * p.z) / (1 + rho);
    std::vector<Vec2> z(n);
    for (int i = 0; i < n; ++i) {
      std::vector<Contribution> c;
      for (int j : nb[i]) c.push_back({j, st[j][i].theta, st[j][i].y});
      z[i] = z_update(st[i][i].theta, st[i][i].y, c, rho);
    }
    for (int i = 0; i < n; ++i)
      for (auto& [j, p] : st[i]) {
        p.z = z[j];
        y_update(p, rho);
      }
  }
  for (int j = 0; j < n; ++j) {
    Vec2 opt = a[j][j];
    for (int i : nb[j]) opt += a[i][j];
    opt /= static_cast<double>(nb[j].size() + 1);
    EXPECT_LT((st[j][j].z - opt).norm(), 1e-9) << "agent " << j;
    EXPECT_LT(residuals(st[j], rho).primal, 1e-9);
  }
}

TEST(Admm, PaperProblemConsensusApproachesTheCentralizedSolution) {
  // Three robots 0.7 m apart on a line (the paper's start spacing), positions frozen, 400
  // ADMM iterations of the real local problems. Expectation: every robot's z_i matches
  // the centralised problem (5) solved by Ipopt to 1e-5, and the copies agree with z.
  auto q = quartic();
  ControllerConfig cfg;
  const std::vector<Vec2> x{{4.0, -0.7}, {4.0, 0.0}, {4.0, 0.7}};
  std::vector<std::unique_ptr<RobotController>> rc;
  for (int i = 0; i < 3; ++i) rc.push_back(std::make_unique<RobotController>(i, *q, cfg, make_solver("newton")));
  const auto nb = neighbour_sets(x, 1.0);
  for (int i = 0; i < 3; ++i) {
    std::vector<NeighbourInfo> info;
    for (int j : nb[i]) info.push_back({j, x[j], rc[j]->theta_self()});
    rc[i]->begin_cycle(x[i], info);
  }
  for (int k = 0; k < 400; ++k) {
    for (auto& r : rc) ASSERT_TRUE(r->solve().ok());
    std::vector<Vec2> z(3);
    for (int i = 0; i < 3; ++i) {
      std::vector<Contribution> c;
      for (int j : nb[i])
        for (const auto& e : rc[j]->update_entries())
          if (e.about == i) c.push_back({j, e.theta, e.y});
      z[i] = rc[i]->compute_z(c);
    }
    for (int i = 0; i < 3; ++i)
      for (int j : nb[i]) rc[i]->set_neighbour_z(j, z[j]);
    for (auto& r : rc) r->update_duals();
  }
  const Problem g = global_problem(*q, cfg, x, 1.0);
  Eigen::VectorXd th(6);
  for (int i = 0; i < 6; ++i) th[i] = 0.5;
  auto ip = make_solver("ipopt");
  ip->setup(g);
  ASSERT_TRUE(ip->solve(g, th).ok());
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT((rc[i]->z_self() - th.segment<2>(2 * i)).norm(), 1e-5) << "robot " << i;
    for (const auto& [j, p] : rc[i]->pairs()) EXPECT_LT((p.theta - p.z).norm(), 1e-5);
  }
}

TEST(Controller, NewNeighbourStartsFromItsBeaconAndDepartedOneIsDropped) {
  auto q = quartic();
  ControllerConfig cfg;
  RobotController rc(0, *q, cfg, make_solver("newton"));
  rc.begin_cycle({3, 0}, {{1, {3, 0.6}, {0.2, 0.9}}});
  ASSERT_EQ(rc.neighbours(), std::vector<int>{1});
  const AdmmPair& p = rc.pairs().at(1);
  EXPECT_EQ(p.y, Vec2::Zero());
  EXPECT_EQ(p.z, Vec2(0.2, 0.9));
  EXPECT_EQ(p.theta, Vec2(0.2, 0.9));
  ASSERT_TRUE(rc.solve().ok());
  rc.compute_z({});
  rc.set_neighbour_z(1, {0.3, 0.3});
  rc.update_duals();
  const Vec2 y1 = rc.pairs().at(1).y;
  EXPECT_NE(y1, Vec2::Zero());
  // Next cycle: 1 persists (keeps its dual), 2 arrives.
  rc.begin_cycle({3, 0}, {{1, {3, 0.6}, {0.0, 0.0}}, {2, {2.5, 0}, {0.4, 0.4}}});
  EXPECT_EQ(rc.pairs().at(1).y, y1) << "a persisting pair keeps its dual (warm start)";
  EXPECT_EQ(rc.pairs().at(2).y, Vec2::Zero());
  // Then 1 leaves.
  rc.begin_cycle({3, 0}, {{2, {2.5, 0}, {0.4, 0.4}}});
  EXPECT_EQ(rc.neighbours(), std::vector<int>{2});
  EXPECT_EQ(rc.problem().pairs.size(), 1u);
  EXPECT_EQ(rc.problem().n(), 4);
}

TEST(Controller, ApplyRuleSelectsThetaOrZ) {
  auto q = quartic();
  ControllerConfig cfg;
  cfg.apply = ApplyRule::z_self;
  RobotController rc(0, *q, cfg, make_solver("newton"));
  rc.begin_cycle({3, 0}, {{1, {3, 0.5}, {0.9, 0.1}}});
  rc.solve();
  rc.compute_z({{1, {0.9, 0.1}, {0, 0}}});
  EXPECT_EQ(rc.applied_theta(), rc.z_self());
  EXPECT_NE(rc.applied_theta(), rc.theta_self());
}

TEST(IdealTeam, PaperScenarioIsSafeConvergesAndCirculates) {
  // The paper's claims for eta = (1, 5, 5) over 60 s (section 6, Fig. 3):
  //  * no collision: the minimum pairwise distance stays >= 2 r = 0.6 m;
  //  * convergence: max_i |phi(x_i)| < 0.01 at the end;
  //  * circulation: every robot goes round in the same direction (sign of angular speed).
  auto q = quartic();
  IdealTeam team(*q, paper_team_config());
  team.run();
  const RunMetrics m = compute_metrics(team.states(), 8, 0.3);
  EXPECT_GE(m.min_distance, 0.6);
  EXPECT_EQ(m.collisions, 0);
  EXPECT_LT(m.final_max_abs_phi, 0.01);
  ASSERT_EQ(m.angular_speed.size(), 8u);
  for (double w : m.angular_speed) {
    EXPECT_GT(w, 0.05) << "counter-clockwise and actually moving";
  }
  for (const auto& it : team.iterations()) ASSERT_TRUE(it.solve.ok());
}

TEST(IdealTeam, SameConfigurationGivesBitIdenticalTrajectories) {
  auto q = quartic();
  TeamConfig cfg = paper_team_config();
  cfg.cycles = 50;
  IdealTeam a(*q, cfg), b(*q, cfg);
  a.run();
  b.run();
  ASSERT_EQ(a.states().size(), b.states().size());
  for (std::size_t k = 0; k < a.states().size(); ++k) ASSERT_EQ(a.states()[k].x, b.states()[k].x);
}

TEST(Centralized, BaselineIsSafeAndCostsNoMoreThanTheDistributedSolution) {
  // The centralised problem (5) is what ADMM approximates with n_max iterations; at the
  // same positions its optimum can only be cheaper. Check it at the start configuration.
  auto q = quartic();
  TeamConfig cfg = paper_team_config();
  IdealTeam dist(*q, cfg);
  dist.step();
  const Problem g = global_problem(*q, cfg.controller, cfg.start, cfg.range);
  Eigen::VectorXd th_d(16), th_c(16);
  for (int i = 0; i < 8; ++i) th_d.segment<2>(2 * i) = dist.robot(i).applied_theta();
  th_c.setConstant(0.5);
  auto ip = make_solver("ipopt");
  ip->setup(g);
  ASSERT_TRUE(ip->solve(g, th_c).ok());
  ProblemWorkspace ws;
  EXPECT_LE(evaluate(g, ws, th_c, 0), evaluate(g, ws, th_d, 0) + 1e-12);

  cfg.cycles = 100;
  CentralizedTeam cen(*q, cfg, "ipopt");
  cen.run();
  for (const auto& s : cen.solves()) ASSERT_TRUE(s.ok());
  EXPECT_GE(compute_metrics(cen.states(), 8, 0.3).min_distance, 0.6);
}
