#pragma once
// The parameterised vector field of eq. (16):
//   kappa(x, theta) = theta1 G(phi) n(x) + theta2 H(phi) R n(x),   n = grad phi / s
// with R the +90 degree rotation (R grad phi is the paper's Hamiltonian field), and
//   s = sqrt(|grad phi|^2 + eps^2).
// kappa is linear in theta: kappa = theta1 u(x) + theta2 v(x).
//
// Guard at the centre: the paper divides by |grad phi|, which vanishes at the curve's
// centre. The paper calls the centre repulsive, but that holds only for theta1 > 0; with
// theta1 < 0 (allowed, |theta| <= theta_max) a robot inside the curve is driven towards
// it, and an optimiser exploring such theta meets the singularity. We use the smooth
// s above with eps = 1e-3 by default: the field is exact for the regularised law, every
// derivative stays finite, and on the paper's curve (|grad phi| >= 2) the field differs
// from the paper's by a relative 1e-3^2 / (2 * 4) ~ 1e-7. (eps = 1e-6 leaves curvature
// ~1/r^2 within r ~ 0.02 m of the centre, where neither Ipopt nor finite differences
// cope.) See docs/MODEL.md.
#include <array>
#include <string>

#include "dmpc/agents/curve.hpp"

namespace dmpc::agents {

// A scalar gain g(phi) with its first two derivatives.
struct Gain {
  enum class Kind { tanh_neg, linear_neg, constant };
  Kind kind = Kind::tanh_neg;
  double k = 1.0;  // tanh_neg: tanh(-k phi); linear_neg: -k phi; constant: k
  void eval(double phi, double& g, double& g1, double& g2) const;
  static Gain parse(const std::string& name, double k);  // "tanh", "linear", "constant"
};

struct FieldParams {
  Gain G{Gain::Kind::tanh_neg, 1.0};   // convergence gain (paper eq. 19: tanh(-phi))
  Gain H{Gain::Kind::constant, 1.0};   // circulation gain (paper eq. 19: 1)
  double grad_eps = 1e-3;
};

// u, v and their derivatives at one point. du[a] is the Hessian of u_a.
struct FieldJet {
  Vec2 u = Vec2::Zero(), v = Vec2::Zero();
  Mat2 Ju = Mat2::Zero(), Jv = Mat2::Zero();  // Ju(a, c) = d u_a / d x_c
  std::array<Mat2, 2> Hu{Mat2::Zero(), Mat2::Zero()}, Hv{Mat2::Zero(), Mat2::Zero()};
};

// order 0: u, v; 1: + Jacobians; 2: + second derivatives.
FieldJet field_jet(const Curve& c, const FieldParams& fp, const Vec2& x, int order);

inline Vec2 kappa(const Curve& c, const FieldParams& fp, const Vec2& x, const Vec2& theta) {
  const FieldJet j = field_jet(c, fp, x, 0);
  return theta[0] * j.u + theta[1] * j.v;
}

}  // namespace dmpc::agents
