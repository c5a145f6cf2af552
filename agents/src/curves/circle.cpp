// Circle of radius r centred at (cx, cy): phi = ((x-cx)^2 + (y-cy)^2) / r^2 - 1.
#include "dmpc/agents/curve.hpp"

namespace dmpc::agents {
namespace {
class Circle final : public Curve {
 public:
  Circle(double r, double cx, double cy) : inv_r2_(1.0 / (r * r)), c_(cx, cy) {}
  std::string name() const override { return "circle"; }
  CurveJet eval(const Vec2& p, int order) const override {
    const Vec2 d = p - c_;
    CurveJet j;
    j.phi = d.squaredNorm() * inv_r2_ - 1.0;
    if (order >= 1) j.grad = 2 * inv_r2_ * d;
    if (order >= 2) j.hess = 2 * inv_r2_ * Mat2::Identity();
    return j;  // third derivatives are zero
  }

 private:
  double inv_r2_;
  Vec2 c_;
};
}  // namespace

void register_curve_circle(CurveRegistry& r) {
  r.add("circle", {[](const CurveParams& p) {
                     if (param(p, "r") <= 0) throw CurveError("curve 'circle': r must be > 0");
                     return std::make_unique<Circle>(param(p, "r"), param(p, "cx"), param(p, "cy"));
                   },
                   {{"r", 2.0}, {"cx", 0.0}, {"cy", 0.0}},
                   "((x-cx)^2 + (y-cy)^2)/r^2 - 1"});
}
}  // namespace dmpc::agents
