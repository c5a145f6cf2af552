#include "dmpc/agents/field.hpp"

#include <cmath>
#include <stdexcept>

namespace dmpc::agents {

void Gain::eval(double phi, double& g, double& g1, double& g2) const {
  switch (kind) {
    case Kind::tanh_neg: {
      const double t = std::tanh(-k * phi);
      g = t;
      g1 = -k * (1 - t * t);
      g2 = -2 * k * k * t * (1 - t * t);  // d/dphi of -k(1 - t^2), with dt/dphi = -k(1 - t^2)
      return;
    }
    case Kind::linear_neg:
      g = -k * phi;
      g1 = -k;
      g2 = 0;
      return;
    case Kind::constant:
      g = k;
      g1 = 0;
      g2 = 0;
      return;
  }
}

Gain Gain::parse(const std::string& name, double k) {
  if (name == "tanh") return {Kind::tanh_neg, k};
  if (name == "linear") return {Kind::linear_neg, k};
  if (name == "constant") return {Kind::constant, k};
  throw std::invalid_argument("unknown gain function '" + name + "' (tanh, linear, constant)");
}

// Notation: p = grad phi, A = Hess phi, T = third derivatives, s = sqrt(p.p + eps^2),
// q = A p (so ds/dx_c = q_c / s), n = p / s.
//   d_c n_a      = A_ac / s - p_a q_c / s^3
//   d_d d_c n_a  = T_acd / s - (A_ac q_d + A_ad q_c + p_a dq_cd) / s^3 + 3 p_a q_c q_d / s^5
//   dq_cd        = sum_b A_bd A_bc + p_b T_bcd
// and for u = G(phi) n (v = H(phi) R n the same with R n):
//   d_c u_a      = G' p_c n_a + G d_c n_a
//   d_d d_c u_a  = G'' p_c p_d n_a + G' A_cd n_a + G' (p_c d_d n_a + p_d d_c n_a) + G d_d d_c n_a
FieldJet field_jet(const Curve& curve, const FieldParams& fp, const Vec2& x, int order) {
  const CurveJet cj = curve.eval(x, order + 1);
  const Vec2& p = cj.grad;
  const double s2 = p.squaredNorm() + fp.grad_eps * fp.grad_eps;
  const double s = std::sqrt(s2);
  const Vec2 n = p / s;
  const Vec2 m(-n.y(), n.x());  // R n
  double G = 0, G1 = 0, G2 = 0, H = 0, H1 = 0, H2 = 0;
  fp.G.eval(cj.phi, G, G1, G2);
  fp.H.eval(cj.phi, H, H1, H2);

  FieldJet fj;
  fj.u = G * n;
  fj.v = H * m;
  if (order < 1) return fj;

  const Mat2& A = cj.hess;
  const Vec2 q = A * p;
  const double s3 = s2 * s;
  const Mat2 Dn = A / s - (p * q.transpose()) / s3;  // Dn(a, c) = d_c n_a
  Mat2 Dm;
  Dm.row(0) = -Dn.row(1);
  Dm.row(1) = Dn.row(0);
  fj.Ju = G1 * n * p.transpose() + G * Dn;
  fj.Jv = H1 * m * p.transpose() + H * Dm;
  if (order < 2) return fj;

  const double s5 = s3 * s2;
  Mat2 dq;  // dq(c, d)
  for (int c = 0; c < 2; ++c)
    for (int d = 0; d < 2; ++d) {
      double v = 0;
      for (int b = 0; b < 2; ++b) v += A(b, d) * A(b, c) + p[b] * cj.t(b, c, d);
      dq(c, d) = v;
    }
  std::array<Mat2, 2> DDn;  // DDn[a](c, d)
  for (int a = 0; a < 2; ++a)
    for (int c = 0; c < 2; ++c)
      for (int d = 0; d < 2; ++d)
        DDn[a](c, d) = cj.t(a, c, d) / s - (A(a, c) * q[d] + A(a, d) * q[c] + p[a] * dq(c, d)) / s3 +
                       3 * p[a] * q[c] * q[d] / s5;
  const std::array<Mat2, 2> DDm{-DDn[1], DDn[0]};
  const Mat2 ppT = p * p.transpose();
  for (int a = 0; a < 2; ++a) {
    const Mat2 sym_n = p * Dn.row(a) + Dn.row(a).transpose() * p.transpose();  // p_c d_d n_a + p_d d_c n_a
    const Mat2 sym_m = p * Dm.row(a) + Dm.row(a).transpose() * p.transpose();
    fj.Hu[a] = G2 * n[a] * ppT + G1 * n[a] * A + G1 * sym_n + G * DDn[a];
    fj.Hv[a] = H2 * m[a] * ppT + H1 * m[a] * A + H1 * sym_m + H * DDm[a];
  }
  return fj;
}

}  // namespace dmpc::agents
