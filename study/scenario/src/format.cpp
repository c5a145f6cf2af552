#include "dmpc/scenario/format.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>

namespace dmpc::study {

std::string format_number(double v, int significant) {
  char b[64];
  if (significant == kShortest) {
    if (std::isfinite(v) && v == std::floor(v) && std::abs(v) < 1e18) return std::to_string(static_cast<long long>(v));
    const auto r = std::to_chars(b, b + sizeof b, v);
    return std::string(b, r.ptr);
  }
  std::snprintf(b, sizeof b, "%.*g", significant, v);
  return b;
}

std::string format_fixed(double v, int decimals) {
  char b[400];  // %.2f of 1e300 has 303 characters
  std::snprintf(b, sizeof b, "%.*f", decimals, v);
  return b;
}

}  // namespace dmpc::study
