#pragma once
// Small-scale fading as a linear power gain G with E[G] = 1, drawn per frame and receiver:
//   rx_dbm = ... + 10 log10(G).
// Models (Rappaport, "Wireless Communications", sec. 5.6; ns-3's
// NakagamiPropagationLossModel draws the same Gamma power, per packet):
//   NoFading        G = 1.
//   RayleighFading  G ~ Exponential(1)     (Var = 1): |h|^2 of a complex Gaussian h.
//   NakagamiFading  G ~ Gamma(m, 1/m)      (Var = 1/m), m >= 0.5; m = 1 is Rayleigh.
//
// Determinism: every draw comes from its own keyed stream
//   RngStream(seed, stream_key("phy.fading", src, dst, frame_seq)),
// so a gain depends on (seed, src, dst, frame_seq) only: not on traffic elsewhere, nor on
// how many draws a rejection sampler took for another frame. Directed: (a -> b) and
// (b -> a) fade independently, as two frames do. The Gamma sampler is our own
// Marsaglia-Tsang ("A simple method for generating gamma variables", ACM TOMS 26(3),
// 2000) with its boost for m < 1 (Gamma(m) = Gamma(m + 1) U^(1/m)); never
// std::gamma_distribution, which differs between standard libraries.
#include <cstdint>

#include "dmpc/netsim/types.hpp"

namespace dmpc::netsim::phy {

// What a fading draw is keyed by.
struct FadingKey {
  std::uint64_t seed;
  NodeId src, dst;
  std::uint64_t frame_seq;  // the sender's frame counter
};

class Fading {
 public:
  virtual ~Fading() = default;
  // Linear power gain, always > 0 (so its dB value is finite), mean 1.
  double power_gain(const FadingKey& k) const { return do_power_gain(k); }

 private:
  virtual double do_power_gain(const FadingKey& k) const = 0;
};

class NoFading final : public Fading {
  double do_power_gain(const FadingKey&) const override { return 1.0; }
};

class RayleighFading final : public Fading {
  double do_power_gain(const FadingKey& k) const override;
};

class NakagamiFading final : public Fading {
 public:
  // m finite and >= 0.5 (the Nakagami distribution's own bound), else std::invalid_argument.
  explicit NakagamiFading(double m);
  double m() const { return m_; }

 private:
  double do_power_gain(const FadingKey& k) const override;
  double m_;
};

}  // namespace dmpc::netsim::phy
