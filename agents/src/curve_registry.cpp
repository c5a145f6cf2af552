#include <sstream>

#include "dmpc/agents/curve.hpp"

namespace dmpc::agents {

#define DMPC_CURVE(name) void register_curve_##name(CurveRegistry&);
#include "curve_list.inc"
#undef DMPC_CURVE

const CurveRegistry& CurveRegistry::instance() {
  static const CurveRegistry reg = [] {
    CurveRegistry r;
#define DMPC_CURVE(name) register_curve_##name(r);
#include "curve_list.inc"
#undef DMPC_CURVE
    return r;
  }();
  return reg;
}

const CurveRegistry::Entry* CurveRegistry::find(const std::string& name) const {
  auto it = entries_.find(name);
  return it == entries_.end() ? nullptr : &it->second;
}

std::vector<std::string> CurveRegistry::names() const {
  std::vector<std::string> out;
  for (const auto& [k, v] : entries_) out.push_back(k);
  return out;
}

std::unique_ptr<Curve> CurveRegistry::make(const std::string& name, const CurveParams& params) const {
  const Entry* e = find(name);
  if (!e) {
    std::ostringstream os;
    os << "unknown curve '" << name << "' (known:";
    for (const auto& n : names()) os << ' ' << n;
    os << ')';
    throw CurveError(os.str());
  }
  CurveParams full = e->defaults;
  for (const auto& [k, v] : params) {
    if (!full.count(k)) {
      std::ostringstream os;
      os << "curve '" << name << "' has no parameter '" << k << "' (parameters:";
      for (const auto& [dk, dv] : e->defaults) os << ' ' << dk;
      os << ')';
      throw CurveError(os.str());
    }
    full[k] = v;
  }
  return e->make(full);
}

}  // namespace dmpc::agents
