#include "dmpc/netsim/phy/fading.hpp"

#include <cmath>
#include <stdexcept>

#include "dmpc/core/rng.hpp"

namespace dmpc::netsim::phy {
namespace {
RngStream stream_for(const FadingKey& k) {
  return RngStream(k.seed, stream_key("phy.fading", static_cast<std::uint64_t>(static_cast<std::uint32_t>(k.src)),
                                      static_cast<std::uint64_t>(static_cast<std::uint32_t>(k.dst)), k.frame_seq));
}

// Gamma(shape, 1) for shape >= 1 (Marsaglia-Tsang). Acceptance is > 95% for every shape,
// so the loop ends after about one pass; its length never matters to other draws since
// the stream is private to one frame.
double gamma_shape_ge1(RngStream& s, double shape) {
  const double d = shape - 1.0 / 3.0;
  const double c = 1.0 / std::sqrt(9.0 * d);
  for (;;) {
    double x, v;
    do {
      x = s.normal(0.0, 1.0);
      v = 1.0 + c * x;
    } while (v <= 0.0);
    v = v * v * v;
    const double u = 1.0 - s.uniform01();  // (0, 1]: its log is finite
    const double x2 = x * x;
    if (u < 1.0 - 0.0331 * x2 * x2) return d * v;
    if (std::log(u) < 0.5 * x2 + d * (1.0 - v + std::log(v))) return d * v;
  }
}

double gamma_unit_scale(RngStream& s, double shape) {
  if (shape >= 1.0) return gamma_shape_ge1(s, shape);
  // Marsaglia-Tsang's boost: Gamma(a) = Gamma(a + 1) * U^(1/a), U in (0, 1].
  const double g = gamma_shape_ge1(s, shape + 1.0);
  const double u = 1.0 - s.uniform01();
  return g * std::pow(u, 1.0 / shape);
}
}  // namespace

double RayleighFading::do_power_gain(const FadingKey& k) const {
  RngStream s = stream_for(k);
  // Exp(1) by inversion from a uniform on the open interval (0, 1) (53 bits, centred), so
  // the gain is never exactly 0 and 10 log10(G) stays finite.
  const double v = (static_cast<double>(s.next_u64() >> 11) + 0.5) * 0x1.0p-53;
  return -std::log(v);
}

NakagamiFading::NakagamiFading(double m) : m_(m) {
  if (!std::isfinite(m) || m < 0.5) throw std::invalid_argument("nakagami m must be finite and >= 0.5");
}

double NakagamiFading::do_power_gain(const FadingKey& k) const {
  RngStream s = stream_for(k);
  return gamma_unit_scale(s, m_) / m_;  // Gamma(m, 1/m): mean 1, variance 1/m
}

}  // namespace dmpc::netsim::phy
