#pragma once
// Closed-loop prediction of one agent under kappa(x, theta) with theta held constant over
// the horizon, with the sensitivities S = dx/dtheta (2x2) and W[a] = d^2 x_a / dtheta^2
// (2x2 symmetric).
//
// The sensitivities are propagated by integrating the augmented system
//   x' = kappa,  S' = K_x S + [u v],
//   W[a]' = sum_c K_x(a,c) W[c] + S^T K_xx[a] S + M_a + M_a^T,  M_a(m,n) = (B_n S)(a,m)
// (K_x = d kappa/dx, K_xx[a] = d^2 kappa_a/dx^2, B_0 = Ju, B_1 = Jv) with the same explicit
// scheme as x. For explicit Runge-Kutta methods this gives exactly the derivatives of the
// discrete map (not an approximation of the continuous ones), so the optimiser sees a
// consistent gradient and Hessian.
#include <vector>

#include "dmpc/agents/field.hpp"

namespace dmpc::agents {

enum class Integrator { euler, rk4 };

struct PredictionParams {
  Integrator integrator = Integrator::euler;
  double step = 0.1;  // h [s]
  int steps = 10;     // K; the horizon is K h (paper: 1 s)
};

struct Trajectory {
  std::vector<Vec2> x;                   // x[0..K]
  std::vector<Mat2> S;                   // order >= 1
  std::vector<std::array<Mat2, 2>> W;    // order >= 2
};

// Fills `out` (reusing its storage) with K + 1 points from x0.
void predict(const Curve& curve, const FieldParams& fp, const PredictionParams& pp, const Vec2& x0,
             const Vec2& theta, int order, Trajectory& out);

// One plant step of length dt: integrates x' = kappa(x, theta) with `substeps` steps.
Vec2 integrate_plant(const Curve& curve, const FieldParams& fp, Integrator integ, const Vec2& x,
                     const Vec2& theta, double dt, int substeps);

}  // namespace dmpc::agents
