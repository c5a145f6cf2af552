// Axis-aligned ellipse with semi-axes (ax, ay): phi = x^2/ax^2 + y^2/ay^2 - 1.
#include "dmpc/agents/curve.hpp"

namespace dmpc::agents {
namespace {
class Ellipse final : public Curve {
 public:
  Ellipse(double ax, double ay) : kx_(1.0 / (ax * ax)), ky_(1.0 / (ay * ay)) {}
  std::string name() const override { return "ellipse"; }
  CurveJet eval(const Vec2& p, int order) const override {
    CurveJet j;
    j.phi = kx_ * p.x() * p.x() + ky_ * p.y() * p.y() - 1.0;
    if (order >= 1) j.grad << 2 * kx_ * p.x(), 2 * ky_ * p.y();
    if (order >= 2) j.hess << 2 * kx_, 0, 0, 2 * ky_;
    return j;
  }

 private:
  double kx_, ky_;
};
}  // namespace

void register_curve_ellipse(CurveRegistry& r) {
  r.add("ellipse", {[](const CurveParams& p) {
                      if (param(p, "ax") <= 0 || param(p, "ay") <= 0) throw CurveError("curve 'ellipse': ax and ay must be > 0");
                      return std::make_unique<Ellipse>(param(p, "ax"), param(p, "ay"));
                    },
                    {{"ax", 3.0}, {"ay", 1.5}},
                    "x^2/ax^2 + y^2/ay^2 - 1"});
}
}  // namespace dmpc::agents
