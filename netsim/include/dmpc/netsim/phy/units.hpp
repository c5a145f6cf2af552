#pragma once
// Power and ratio conversions for the PHY models, and the receiver's thermal noise floor.
//
// Units across dmpc::netsim::phy: absolute power in dBm at the API and in W wherever
// powers are summed (interference adds in W, never in dB); gains and losses in dB; linear
// ratios (SINR, fading gain) are plain doubles; bandwidth in Hz.
//
// thermal_noise_w follows ns-3's InterferenceHelper::CalculateSnr (src/wifi/model/
// interference-helper.cc): N = F k T B with T = 290 K and ns-3's own Boltzmann constant
// 1.3803e-23 J/K (CODATA's is 1.380649e-23; ns-3's value is kept so that a noise floor
// here equals ns-3's to the last bit: kT = -173.977 dBm/Hz, the "-174 dBm/Hz" of the
// textbooks). For 20 MHz and F = 7 dB: -100.97 dBm + 7 dB = -93.97 dBm.
#include <cmath>

namespace dmpc::netsim::phy {

inline double dbm_to_w(double dbm) { return std::pow(10.0, dbm / 10.0) / 1000.0; }
inline double w_to_dbm(double w) { return 10.0 * std::log10(w * 1000.0); }
inline double db_to_ratio(double db) { return std::pow(10.0, db / 10.0); }
inline double ratio_to_db(double ratio) { return 10.0 * std::log10(ratio); }

inline constexpr double kBoltzmannNs3 = 1.3803e-23;  // J/K, as ns-3's InterferenceHelper
inline constexpr double kNoiseTemperatureK = 290.0;

// F k T B in W: the noise power a receiver of noise figure F (dB) sees in B Hz.
inline double thermal_noise_w(double bandwidth_hz, double noise_figure_db) {
  return db_to_ratio(noise_figure_db) * kBoltzmannNs3 * kNoiseTemperatureK * bandwidth_hz;
}

}  // namespace dmpc::netsim::phy
