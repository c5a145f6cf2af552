// Superellipse |x/ax|^n + |y/ay|^n - 1 with n >= 3 (so that the third derivatives the
// exact Hessian needs exist everywhere; n = 4 is the usual "squircle").
#include <cmath>

#include "dmpc/agents/curve.hpp"

namespace dmpc::agents {
namespace {
// Derivatives of f(s) = |s|^n for k = 0..3.
void pow_jet(double s, double n, double out[4]) {
  const double a = std::abs(s), sg = s < 0 ? -1.0 : 1.0;
  out[0] = std::pow(a, n);
  out[1] = n * std::pow(a, n - 1) * sg;
  out[2] = n * (n - 1) * std::pow(a, n - 2);
  out[3] = n * (n - 1) * (n - 2) * std::pow(a, n - 3) * sg;
}
class Superellipse final : public Curve {
 public:
  Superellipse(double ax, double ay, double n) : ax_(ax), ay_(ay), n_(n) {}
  std::string name() const override { return "superellipse"; }
  CurveJet eval(const Vec2& p, int order) const override {
    double fx[4], fy[4];
    pow_jet(p.x() / ax_, n_, fx);
    pow_jet(p.y() / ay_, n_, fy);
    CurveJet j;
    j.phi = fx[0] + fy[0] - 1.0;
    if (order >= 1) j.grad << fx[1] / ax_, fy[1] / ay_;
    if (order >= 2) j.hess << fx[2] / (ax_ * ax_), 0, 0, fy[2] / (ay_ * ay_);
    if (order >= 3) j.third = {fx[3] / (ax_ * ax_ * ax_), 0, 0, fy[3] / (ay_ * ay_ * ay_)};
    return j;
  }

 private:
  double ax_, ay_, n_;
};
}  // namespace

void register_curve_superellipse(CurveRegistry& r) {
  r.add("superellipse", {[](const CurveParams& p) {
                           if (param(p, "ax") <= 0 || param(p, "ay") <= 0) throw CurveError("curve 'superellipse': ax and ay must be > 0");
                           if (param(p, "n") < 3) throw CurveError("curve 'superellipse': n must be >= 3 (third derivatives must exist)");
                           return std::make_unique<Superellipse>(param(p, "ax"), param(p, "ay"), param(p, "n"));
                         },
                         {{"ax", 2.5}, {"ay", 1.5}, {"n", 4.0}},
                         "|x/ax|^n + |y/ay|^n - 1, n >= 3"});
}
}  // namespace dmpc::agents
