// Tests of the controller mathematics: curves, field, prediction, local problem.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>

#include "dmpc/agents/curve.hpp"
#include "dmpc/agents/field.hpp"
#include "dmpc/agents/prediction.hpp"
#include "dmpc/agents/problem.hpp"
#include "dmpc/core/rng.hpp"

using namespace dmpc;
using namespace dmpc::agents;

namespace {

std::unique_ptr<Curve> curve(const std::string& name) { return CurveRegistry::instance().make(name, {}); }

// Derived tolerance for central differences. With step h the central difference D(h) has
// truncation error ~ c h^2 and rounding error ~ eps_mach |f| / h. Richardson: D(2h) - D(h)
// ~ 3 c h^2, so |D(h) - D(2h)| / 3 estimates the truncation error of D(h) at this very
// point (it is large only where the function's third derivative is, e.g. on trajectories
// that pass near the curve's centre). We accept
//   |analytic - D(h)| <= 10 * |D(h) - D(2h)| / 3 + 1e-8 (1 + |analytic|),
// the second term covering rounding (~1e-11 here). A wrong derivative is off by O(|value|)
// and fails this by orders of magnitude.
constexpr double kFdStep = 1e-5;
::testing::AssertionResult fd_agrees(double analytic, double d_h, double d_2h) {
  const double tol = 10 * std::abs(d_h - d_2h) / 3 + 1e-8 * (1 + std::abs(analytic));
  if (std::abs(analytic - d_h) <= tol) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "analytic " << analytic << " vs finite difference " << d_h << " (2h: " << d_2h
                                       << "), tolerance " << tol;
}

Vec2 random_point(RngStream& r, double lo, double hi) { return {r.uniform(lo, hi), r.uniform(lo, hi)}; }

}  // namespace

TEST(Curve, RegistryKnowsEveryShippedCurveAndRejectsUnknownParameters) {
  const auto names = CurveRegistry::instance().names();
  for (const char* n : {"circle", "ellipse", "quartic", "superellipse"})
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
  EXPECT_THROW(CurveRegistry::instance().make("quartic", {{"d", 1.0}}), CurveError);
  EXPECT_THROW(CurveRegistry::instance().make("spiral", {}), CurveError);
  EXPECT_THROW(CurveRegistry::instance().make("circle", {{"r", -1.0}}), CurveError);
}

TEST(Curve, PaperQuarticHasTheStatedShape) {
  // phi = x^4/16 - 2/5 x^2 y^2 + y^4 - 1: crosses the x axis at x = +-2, the y axis at
  // y = +-1, and is negative at the origin (inside) and positive at the robots' start.
  auto q = curve("quartic");
  EXPECT_NEAR(q->phi({2, 0}), 0, 1e-15);
  EXPECT_NEAR(q->phi({0, 1}), 0, 1e-15);
  EXPECT_LT(q->phi({0, 0}), 0);
  EXPECT_GT(q->phi({4, 0}), 0);
}

TEST(Curve, DerivativesMatchFiniteDifferencesForEveryCurve) {
  RngStream r(1, stream_key("test.curve"));
  for (const auto& name : CurveRegistry::instance().names()) {
    auto c = curve(name);
    for (int t = 0; t < 50; ++t) {
      const Vec2 x = random_point(r, -3, 3);
      const CurveJet j = c->eval(x, 3);
      for (int a = 0; a < 2; ++a) {
        Vec2 e = Vec2::Zero();
        e[a] = kFdStep;
        const CurveJet jp = c->eval(x + e, 3), jm = c->eval(x - e, 3);
        const CurveJet jp2 = c->eval(x + 2 * e, 3), jm2 = c->eval(x - 2 * e, 3);
        const double h = kFdStep;
        EXPECT_TRUE(fd_agrees(j.grad[a], (jp.phi - jm.phi) / (2 * h), (jp2.phi - jm2.phi) / (4 * h))) << name;
        for (int b = 0; b < 2; ++b) {
          EXPECT_TRUE(fd_agrees(j.hess(b, a), (jp.grad[b] - jm.grad[b]) / (2 * h), (jp2.grad[b] - jm2.grad[b]) / (4 * h))) << name;
          for (int c2 = 0; c2 < 2; ++c2)
            EXPECT_TRUE(fd_agrees(j.t(b, c2, a), (jp.hess(b, c2) - jm.hess(b, c2)) / (2 * h),
                                  (jp2.hess(b, c2) - jm2.hess(b, c2)) / (4 * h))) << name;
        }
      }
    }
  }
}

TEST(Field, IsTangentOnTheCurveAndHasTheParameterNorms) {
  // On phi = 0: G(0) = tanh(0) = 0, so kappa = theta2 R n: orthogonal to grad phi, with
  // norm |theta2| |grad phi| / sqrt(|grad phi|^2 + eps^2) (the documented centre guard).
  auto q = curve("quartic");
  FieldParams fp;
  for (int k = 0; k < 64; ++k) {
    // points on the x-axis branch and a general point found by bisection along a ray
    const double ang = 2 * M_PI * k / 64;
    const Vec2 dir(std::cos(ang), std::sin(ang));
    double lo = 0.01, hi = 10;
    for (int it = 0; it < 200; ++it) {
      const double mid = 0.5 * (lo + hi);
      (q->phi(mid * dir) < 0 ? lo : hi) = mid;
    }
    const Vec2 x = 0.5 * (lo + hi) * dir;
    const Vec2 k2 = kappa(*q, fp, x, {0.7, 0.4});
    const Vec2 g = q->eval(x, 1).grad;
    EXPECT_NEAR(k2.dot(g) / g.norm(), 0.0, 1e-9) << "tangent at angle " << ang;
    EXPECT_NEAR(k2.norm(), 0.4 * g.norm() / std::sqrt(g.squaredNorm() + fp.grad_eps * fp.grad_eps), 1e-9);
  }
}

TEST(Field, PhiMagnitudeDecreasesOffTheCurveForPositiveTheta1) {
  // d/dt phi = grad phi . kappa = theta1 tanh(-phi) |grad phi|^2 / s, which has the sign of
  // -phi for theta1 > 0 (the circulation term is orthogonal to grad phi). So |phi|
  // decreases along the flow wherever grad phi != 0.
  auto q = curve("quartic");
  FieldParams fp;
  RngStream r(2, stream_key("test.field.decrease"));
  for (int t = 0; t < 500; ++t) {
    const Vec2 x = random_point(r, -4, 4);
    const CurveJet j = q->eval(x, 1);
    if (std::abs(j.phi) < 1e-6 || j.grad.norm() < 1e-3) continue;
    const Vec2 th(r.uniform(0.05, 1.0), r.uniform(-1.0, 1.0));
    const double dphi = j.grad.dot(kappa(*q, fp, x, th));
    EXPECT_LT(j.phi * dphi, 0.0) << "at " << x.transpose();
  }
}

TEST(Field, IsGuardedAtTheCentreWhereTheGradientVanishes) {
  // grad phi = 0 at the origin: the regularised normal is 0/eps = 0, so kappa = 0 and every
  // derivative is finite (no NaN).
  auto q = curve("quartic");
  FieldParams fp;
  const FieldJet j = field_jet(*q, fp, {0, 0}, 2);
  EXPECT_EQ(j.u.norm(), 0.0);
  EXPECT_EQ(j.v.norm(), 0.0);
  EXPECT_TRUE(j.Ju.allFinite() && j.Jv.allFinite() && j.Hu[0].allFinite() && j.Hv[1].allFinite());
}

TEST(Field, JacobiansAndSecondDerivativesMatchFiniteDifferences) {
  RngStream r(3, stream_key("test.field.fd"));
  for (const auto& name : CurveRegistry::instance().names()) {
    auto c = curve(name);
    for (const char* gname : {"tanh", "linear"}) {
      FieldParams fp;
      fp.G = Gain::parse(gname, 1.3);
      fp.H = Gain::parse("tanh", 0.7);  // a non-constant H exercises H' and H''
      for (int t = 0; t < 30; ++t) {
        const Vec2 x = random_point(r, -3, 3);
        if (c->eval(x, 1).grad.norm() < 0.05) continue;
        const FieldJet j = field_jet(*c, fp, x, 2);
        for (int d = 0; d < 2; ++d) {
          Vec2 e = Vec2::Zero();
          e[d] = kFdStep;
          const FieldJet jp = field_jet(*c, fp, x + e, 2), jm = field_jet(*c, fp, x - e, 2);
          const FieldJet jp2 = field_jet(*c, fp, x + 2 * e, 2), jm2 = field_jet(*c, fp, x - 2 * e, 2);
          const double h = kFdStep;
          for (int a = 0; a < 2; ++a) {
            EXPECT_TRUE(fd_agrees(j.Ju(a, d), (jp.u[a] - jm.u[a]) / (2 * h), (jp2.u[a] - jm2.u[a]) / (4 * h))) << name << gname;
            EXPECT_TRUE(fd_agrees(j.Jv(a, d), (jp.v[a] - jm.v[a]) / (2 * h), (jp2.v[a] - jm2.v[a]) / (4 * h))) << name << gname;
            for (int cc = 0; cc < 2; ++cc) {
              EXPECT_TRUE(fd_agrees(j.Hu[a](cc, d), (jp.Ju(a, cc) - jm.Ju(a, cc)) / (2 * h), (jp2.Ju(a, cc) - jm2.Ju(a, cc)) / (4 * h))) << name << gname;
              EXPECT_TRUE(fd_agrees(j.Hv[a](cc, d), (jp.Jv(a, cc) - jm.Jv(a, cc)) / (2 * h), (jp2.Jv(a, cc) - jm2.Jv(a, cc)) / (4 * h))) << name << gname;
            }
          }
        }
      }
    }
  }
}

class PredictionSensitivity : public ::testing::TestWithParam<Integrator> {};

TEST_P(PredictionSensitivity, FirstAndSecondOrderMatchFiniteDifferencesOfTheDiscreteMap) {
  // S and W are the exact derivatives of the discrete rollout, so central differences of
  // x_K (and of S_K) in theta must agree to the FD tolerance.
  auto q = curve("quartic");
  FieldParams fp;
  PredictionParams pp;
  pp.integrator = GetParam();
  RngStream r(4, stream_key("test.pred"));
  Trajectory tr, tp, tm, tp2, tm2;
  for (int t = 0; t < 40; ++t) {
    const Vec2 x0 = random_point(r, -4, 4);
    if (q->eval(x0, 1).grad.norm() < 0.2) continue;
    const Vec2 th(r.uniform(-1, 1), r.uniform(-1, 1));
    predict(*q, fp, pp, x0, th, 2, tr);
    for (int m = 0; m < 2; ++m) {
      Vec2 e = Vec2::Zero();
      e[m] = kFdStep;
      predict(*q, fp, pp, x0, th + e, 2, tp);
      predict(*q, fp, pp, x0, th - e, 2, tm);
      predict(*q, fp, pp, x0, th + 2 * e, 2, tp2);
      predict(*q, fp, pp, x0, th - 2 * e, 2, tm2);
      const double h = kFdStep;
      for (std::size_t k = 1; k < tr.x.size(); ++k)
        for (int a = 0; a < 2; ++a) {
          ASSERT_TRUE(fd_agrees(tr.S[k](a, m), (tp.x[k][a] - tm.x[k][a]) / (2 * h), (tp2.x[k][a] - tm2.x[k][a]) / (4 * h))) << "k=" << k;
          for (int n = 0; n < 2; ++n)
            ASSERT_TRUE(fd_agrees(tr.W[k][a](n, m), (tp.S[k](a, n) - tm.S[k](a, n)) / (2 * h),
                                  (tp2.S[k](a, n) - tm2.S[k](a, n)) / (4 * h))) << "k=" << k;
        }
    }
  }
}
INSTANTIATE_TEST_SUITE_P(Integrators, PredictionSensitivity, ::testing::Values(Integrator::euler, Integrator::rk4));

TEST(Prediction, Rk4PlantConvergesAtFourthOrder) {
  // Halving the step of RK4 divides the one-step-of-dt error by ~16; we check the ratio of
  // errors against a 256-substep reference lies in [10, 22] (order 4 +- a margin).
  auto q = curve("quartic");
  FieldParams fp;
  const Vec2 x0(3.0, 0.5), th(0.8, 0.6);
  const Vec2 ref = integrate_plant(*q, fp, Integrator::rk4, x0, th, 0.4, 256);
  const double e1 = (integrate_plant(*q, fp, Integrator::rk4, x0, th, 0.4, 2) - ref).norm();
  const double e2 = (integrate_plant(*q, fp, Integrator::rk4, x0, th, 0.4, 4) - ref).norm();
  EXPECT_GT(e1 / e2, 10);
  EXPECT_LT(e1 / e2, 22);
}

namespace {
Problem random_local_problem(RngStream& r, const Curve& c, int neighbours) {
  Problem p;
  p.curve = &c;
  const Vec2 xi = random_point(r, -3, 3);
  Problem::Agent self;
  self.id = 0;
  self.x0 = xi;
  self.regularize = true;
  self.admm = true;
  self.y = {r.uniform(-1, 1), r.uniform(-1, 1)};
  self.z = {r.uniform(-1, 1), r.uniform(-1, 1)};
  p.agents.push_back(self);
  for (int j = 1; j <= neighbours; ++j) {
    Problem::Agent a;
    a.id = j;
    const double ang = r.uniform(0, 2 * M_PI), d = r.uniform(0.4, 1.0);
    a.x0 = xi + d * Vec2(std::cos(ang), std::sin(ang));
    a.admm = true;
    a.y = {r.uniform(-1, 1), r.uniform(-1, 1)};
    a.z = {r.uniform(-1, 1), r.uniform(-1, 1)};
    p.agents.push_back(a);
    p.pairs.push_back({0, j, p.weights.eta3});
  }
  return p;
}
}  // namespace

TEST(LocalProblem, ExactGradientAndHessianMatchFiniteDifferences) {
  auto q = curve("quartic");
  RngStream r(5, stream_key("test.problem.fd"));
  ProblemWorkspace ws;
  for (int t = 0; t < 60; ++t) {
    Problem p = random_local_problem(r, *q, t % 7);
    p.prediction.integrator = t % 2 ? Integrator::rk4 : Integrator::euler;
    const int n = p.n();
    Eigen::VectorXd th(n);
    for (int i = 0; i < n; ++i) th[i] = r.uniform(-0.9, 0.9);
    Eigen::VectorXd g, gp, gm, gp2, gm2;
    Eigen::MatrixXd H, Hd;
    evaluate(p, ws, th, 2, &g, &H);
    EXPECT_TRUE(H == H.transpose()) << "the Hessian is exactly symmetric";
    for (int i = 0; i < n; ++i) {
      Eigen::VectorXd e = Eigen::VectorXd::Zero(n);
      e[i] = kFdStep;
      const double fp = evaluate(p, ws, th + e, 1, &gp);
      const double fm = evaluate(p, ws, th - e, 1, &gm);
      const double fp2 = evaluate(p, ws, th + 2 * e, 1, &gp2);
      const double fm2 = evaluate(p, ws, th - 2 * e, 1, &gm2);
      const double h = kFdStep;
      ASSERT_TRUE(fd_agrees(g[i], (fp - fm) / (2 * h), (fp2 - fm2) / (4 * h))) << "grad " << i << " problem " << t;
      for (int k = 0; k < n; ++k)
        ASSERT_TRUE(fd_agrees(H(k, i), (gp[k] - gm[k]) / (2 * h), (gp2[k] - gm2[k]) / (4 * h)))
            << "hess " << k << "," << i << " problem " << t;
    }
  }
}

TEST(LocalProblem, CostIsTheTrapezoidQuadratureOfTheStageCost) {
  // Two agents that do not move (theta = 0): the pair term is constant in time, so its
  // trapezoid integral over T = 1 s is exactly w * exp(-zeta (d^2 - eps)) * T.
  auto q = curve("circle");
  Problem p;
  p.curve = q.get();
  Problem::Agent a, b;
  a.x0 = {0.5, 0.0};
  b.x0 = {0.5, 0.8};
  p.agents = {a, b};
  p.pairs = {{0, 1, 5.0}};
  ProblemWorkspace ws;
  const double J = evaluate(p, ws, Eigen::VectorXd::Zero(4), 0);
  EXPECT_NEAR(J, 5.0 * std::exp(-10 * (0.64 - 0.36)) * 1.0, 1e-12);
}

// evaluate() reuses a rollout computed at a higher order for a lower one; that is exact
// only because the positions are computed by the same operations at every order.
TEST(Prediction, PositionsAreTheSameBitsAtEveryOrder) {
  FieldParams fp;
  RngStream r(6, stream_key("test.pred.orders"));
  for (const std::string& name : CurveRegistry::instance().names()) {
    auto c = curve(name);
    for (Integrator integ : {Integrator::euler, Integrator::rk4}) {
      PredictionParams pp;
      pp.integrator = integ;
      Trajectory t0, t1, t2;
      for (int t = 0; t < 20; ++t) {
        const Vec2 x0 = random_point(r, -4, 4);
        const Vec2 th(r.uniform(-1, 1), r.uniform(-1, 1));
        predict(*c, fp, pp, x0, th, 0, t0);
        predict(*c, fp, pp, x0, th, 1, t1);
        predict(*c, fp, pp, x0, th, 2, t2);
        for (std::size_t k = 0; k < t0.x.size(); ++k)
          for (int a = 0; a < 2; ++a) {
            ASSERT_EQ(std::bit_cast<std::uint64_t>(t0.x[k][a]), std::bit_cast<std::uint64_t>(t1.x[k][a])) << name << " k=" << k;
            ASSERT_EQ(std::bit_cast<std::uint64_t>(t0.x[k][a]), std::bit_cast<std::uint64_t>(t2.x[k][a])) << name << " k=" << k;
          }
      }
    }
  }
}

TEST(LocalProblem, AReusedWorkspaceGivesTheBitsOfAFreshOneWhateverChangedBetweenCalls) {
  auto q = curve("quartic");
  RngStream r(7, stream_key("test.problem.reuse"));
  Problem p = random_local_problem(r, *q, 4);
  const int n = p.n();
  Eigen::VectorXd th(n);
  for (int i = 0; i < n; ++i) th[i] = r.uniform(-0.9, 0.9);
  ProblemWorkspace reused;
  const auto same_as_fresh = [&](int order) {
    ProblemWorkspace fresh;
    Eigen::VectorXd g1, g2;
    Eigen::MatrixXd H1, H2;
    const double f1 = evaluate(p, reused, th, order, &g1, &H1);
    const double f2 = evaluate(p, fresh, th, order, &g2, &H2);
    if (std::bit_cast<std::uint64_t>(f1) != std::bit_cast<std::uint64_t>(f2)) return false;
    if (order >= 1 && std::memcmp(g1.data(), g2.data(), sizeof(double) * static_cast<std::size_t>(n)) != 0) return false;
    return order < 2 || std::memcmp(H1.data(), H2.data(), sizeof(double) * static_cast<std::size_t>(n * n)) == 0;
  };
  EXPECT_TRUE(same_as_fresh(0));
  EXPECT_TRUE(same_as_fresh(2)) << "order 2 after order 0 at the same point";
  EXPECT_TRUE(same_as_fresh(0)) << "order 0 after order 2";
  EXPECT_TRUE(same_as_fresh(2)) << "the same point again";
  p.agents[0].y = {0.3, -0.2};
  p.agents[2].z = {0.1, 0.4};
  EXPECT_TRUE(same_as_fresh(2)) << "new ADMM data";
  th[3] += 1e-9;
  EXPECT_TRUE(same_as_fresh(2)) << "one agent's theta changed";
  p.agents[3].x0.x() += 1e-9;
  EXPECT_TRUE(same_as_fresh(2)) << "one agent's start changed";
  th[0] = -0.0;
  EXPECT_TRUE(same_as_fresh(2));
  th[0] = 0.0;
  EXPECT_TRUE(same_as_fresh(2)) << "+0 after -0";
  p.prediction.integrator = Integrator::rk4;
  EXPECT_TRUE(same_as_fresh(1)) << "another integrator";
  p.field.G.k = 2;
  EXPECT_TRUE(same_as_fresh(2)) << "another gain";
  auto c = curve("circle");
  p.curve = c.get();
  EXPECT_TRUE(same_as_fresh(2)) << "another curve";
}
