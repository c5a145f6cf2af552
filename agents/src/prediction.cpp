#include "dmpc/agents/prediction.hpp"

namespace dmpc::agents {
namespace {

struct Aug {
  Vec2 x;
  Mat2 S;
  std::array<Mat2, 2> W;
};

void axpy(Aug& out, const Aug& a, double h, const Aug& d, int order) {
  out.x = a.x + h * d.x;
  if (order >= 1) out.S = a.S + h * d.S;
  if (order >= 2)
    for (int i = 0; i < 2; ++i) out.W[i] = a.W[i] + h * d.W[i];
}

void rhs(const Curve& c, const FieldParams& fp, const Vec2& th, const Aug& y, int order, Aug& dy) {
  const FieldJet j = field_jet(c, fp, y.x, order);
  dy.x = th[0] * j.u + th[1] * j.v;
  if (order < 1) return;
  const Mat2 Kx = th[0] * j.Ju + th[1] * j.Jv;
  Mat2 Kth;
  Kth.col(0) = j.u;
  Kth.col(1) = j.v;
  dy.S = Kx * y.S + Kth;
  if (order < 2) return;
  const Mat2 B0S = j.Ju * y.S, B1S = j.Jv * y.S;
  for (int a = 0; a < 2; ++a) {
    const Mat2 Kxx = th[0] * j.Hu[a] + th[1] * j.Hv[a];
    Mat2 M;
    M.col(0) = B0S.row(a).transpose();
    M.col(1) = B1S.row(a).transpose();
    dy.W[a] = Kx(a, 0) * y.W[0] + Kx(a, 1) * y.W[1] + y.S.transpose() * Kxx * y.S + M + M.transpose();
  }
}

void step(const Curve& c, const FieldParams& fp, Integrator integ, const Vec2& th, double h, int order, Aug& y) {
  Aug k1, k2, k3, k4, t;
  rhs(c, fp, th, y, order, k1);
  if (integ == Integrator::euler) {
    axpy(y, y, h, k1, order);
    return;
  }
  axpy(t, y, h / 2, k1, order);
  rhs(c, fp, th, t, order, k2);
  axpy(t, y, h / 2, k2, order);
  rhs(c, fp, th, t, order, k3);
  axpy(t, y, h, k3, order);
  rhs(c, fp, th, t, order, k4);
  y.x += h / 6 * (k1.x + 2 * k2.x + 2 * k3.x + k4.x);
  if (order >= 1) y.S += h / 6 * (k1.S + 2 * k2.S + 2 * k3.S + k4.S);
  if (order >= 2)
    for (int a = 0; a < 2; ++a) y.W[a] += h / 6 * (k1.W[a] + 2 * k2.W[a] + 2 * k3.W[a] + k4.W[a]);
}

}  // namespace

void predict(const Curve& curve, const FieldParams& fp, const PredictionParams& pp, const Vec2& x0,
             const Vec2& theta, int order, Trajectory& out) {
  const auto n = static_cast<std::size_t>(pp.steps + 1);
  out.x.resize(n);
  if (order >= 1) out.S.resize(n);
  if (order >= 2) out.W.resize(n);
  Aug y{x0, Mat2::Zero(), {Mat2::Zero(), Mat2::Zero()}};
  for (std::size_t k = 0;; ++k) {
    out.x[k] = y.x;
    if (order >= 1) out.S[k] = y.S;
    if (order >= 2) out.W[k] = y.W;
    if (k + 1 == n) break;
    step(curve, fp, pp.integrator, theta, pp.step, order, y);
  }
}

Vec2 integrate_plant(const Curve& curve, const FieldParams& fp, Integrator integ, const Vec2& x,
                     const Vec2& theta, double dt, int substeps) {
  Aug y{x, Mat2::Zero(), {Mat2::Zero(), Mat2::Zero()}};
  const double h = dt / substeps;
  for (int i = 0; i < substeps; ++i) step(curve, fp, integ, theta, h, 0, y);
  return y.x;
}

}  // namespace dmpc::agents
