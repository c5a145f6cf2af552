#pragma once
// Curve: an implicit closed planar curve phi(x) = 0 with phi < 0 inside and phi > 0
// outside, together with its derivatives up to third order (the exact Hessian of the local
// problem needs d^2 kappa / dx^2, hence d^3 phi).
//
// Adding a curve means adding one file under agents/src/curves/: it defines a Curve
// subclass and a function `void register_curve_<file name>(CurveRegistry&)`; the build
// finds the file and calls the function (see agents/CMakeLists.txt).
#include <Eigen/Core>
#include <array>
#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace dmpc::agents {

using Vec2 = Eigen::Vector2d;
using Mat2 = Eigen::Matrix2d;

// phi and its derivatives at one point. t[k] is the third derivative with k derivatives in
// y and 3-k in x: t = {phi_xxx, phi_xxy, phi_xyy, phi_yyy}.
struct CurveJet {
  double phi = 0;
  Vec2 grad = Vec2::Zero();
  Mat2 hess = Mat2::Zero();
  std::array<double, 4> third{};
  // Third derivative d^3 phi / dx_a dx_b dx_c for a, b, c in {0, 1}.
  double t(int a, int b, int c) const { return third[static_cast<std::size_t>(a + b + c)]; }
};

class Curve {
 public:
  virtual ~Curve() = default;
  virtual std::string name() const = 0;
  // order 0: phi; 1: + gradient; 2: + Hessian; 3: + third derivatives.
  virtual CurveJet eval(const Vec2& x, int order) const = 0;
  double phi(const Vec2& x) const { return eval(x, 0).phi; }
};

// Named real parameters with defaults; unknown names are rejected by the factory.
using CurveParams = std::map<std::string, double>;

class CurveError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

class CurveRegistry {
 public:
  using Factory = std::function<std::unique_ptr<Curve>(const CurveParams&)>;
  struct Entry {
    Factory make;
    CurveParams defaults;  // every accepted parameter, with its default value
    std::string help;
  };
  static const CurveRegistry& instance();  // filled once from the generated list; immutable
  void add(const std::string& name, Entry e) { entries_[name] = std::move(e); }
  // Throws CurveError naming the curve or parameter at fault.
  std::unique_ptr<Curve> make(const std::string& name, const CurveParams& params) const;
  std::vector<std::string> names() const;
  const Entry* find(const std::string& name) const;

 private:
  std::map<std::string, Entry> entries_;
};

// Reads a parameter that the registry has already defaulted.
inline double param(const CurveParams& p, const char* key) { return p.at(key); }

}  // namespace dmpc::agents
