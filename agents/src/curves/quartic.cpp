// The paper's quartic (eq. 18): phi = a x^4 + b x^2 y^2 + c y^4 - 1, with a = 1/16,
// b = -2/5, c = 1 by default.
#include "dmpc/agents/curve.hpp"

namespace dmpc::agents {
namespace {
class Quartic final : public Curve {
 public:
  Quartic(double a, double b, double c) : a_(a), b_(b), c_(c) {}
  std::string name() const override { return "quartic"; }
  CurveJet eval(const Vec2& p, int order) const override {
    const double x = p.x(), y = p.y(), x2 = x * x, y2 = y * y;
    CurveJet j;
    j.phi = a_ * x2 * x2 + b_ * x2 * y2 + c_ * y2 * y2 - 1.0;
    if (order < 1) return j;
    j.grad << 4 * a_ * x2 * x + 2 * b_ * x * y2, 2 * b_ * x2 * y + 4 * c_ * y2 * y;
    if (order < 2) return j;
    const double hxy = 4 * b_ * x * y;
    j.hess << 12 * a_ * x2 + 2 * b_ * y2, hxy, hxy, 2 * b_ * x2 + 12 * c_ * y2;
    if (order < 3) return j;
    j.third = {24 * a_ * x, 4 * b_ * y, 4 * b_ * x, 24 * c_ * y};
    return j;
  }

 private:
  double a_, b_, c_;
};
}  // namespace

void register_curve_quartic(CurveRegistry& r) {
  r.add("quartic", {[](const CurveParams& p) {
                      return std::make_unique<Quartic>(param(p, "a"), param(p, "b"), param(p, "c"));
                    },
                    {{"a", 1.0 / 16}, {"b", -2.0 / 5}, {"c", 1.0}},
                    "a x^4 + b x^2 y^2 + c y^4 - 1 (the paper's eq. 18)"});
}
}  // namespace dmpc::agents
