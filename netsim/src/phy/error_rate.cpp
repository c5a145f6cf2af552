#include "dmpc/netsim/phy/error_rate.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace dmpc::netsim::phy {

double NistErrorRateModel::uncoded_ber(Modulation m, double snr) {
  switch (m) {
    case Modulation::bpsk: return 0.5 * std::erfc(std::sqrt(snr));
    case Modulation::qpsk: return 0.5 * std::erfc(std::sqrt(snr / 2.0));
    case Modulation::qam16:
    case Modulation::qam64: {
      const unsigned size = constellation_size(m);
      // ns-3: z = sqrt(snr / ((2 * (M - 1)) / 3)) with integer division (exact here).
      const double z = std::sqrt(snr / static_cast<double>((2 * (size - 1)) / 3));
      const double bits_per_symbol = std::sqrt(static_cast<double>(size));  // sqrt(M), as ns-3 names it
      return ((bits_per_symbol - 1) / (bits_per_symbol * std::log2(bits_per_symbol))) * std::erfc(z);
    }
  }
  return 0.5;
}

double NistErrorRateModel::coded_bit_error(double p, std::uint8_t num, std::uint8_t den) {
  const double d = std::sqrt(4.0 * p * (1.0 - p));
  const auto pw = [d](int k) { return std::pow(d, k); };
  if (num == 1 && den == 2) {
    // Table 3.1.1 of the NIST report (ns-3's bValue 1).
    return 0.5 * (36.0 * pw(10) + 211.0 * pw(12) + 1404.0 * pw(14) + 11633.0 * pw(16) + 77433.0 * pw(18) +
                  502690.0 * pw(20) + 3322763.0 * pw(22) + 21292910.0 * pw(24) + 134365911.0 * pw(26));
  }
  if (num == 2 && den == 3) {
    const double b = 2.0;
    return 1.0 / (2.0 * b) *
           (3.0 * pw(6) + 70.0 * pw(7) + 285.0 * pw(8) + 1276.0 * pw(9) + 6160.0 * pw(10) + 27128.0 * pw(11) +
            117019.0 * pw(12) + 498860.0 * pw(13) + 2103891.0 * pw(14) + 8784123.0 * pw(15));
  }
  if (num == 3 && den == 4) {
    const double b = 3.0;
    return 1.0 / (2.0 * b) *
           (42.0 * pw(5) + 201.0 * pw(6) + 1492.0 * pw(7) + 10469.0 * pw(8) + 62935.0 * pw(9) + 379644.0 * pw(10) +
            2253373.0 * pw(11) + 13073811.0 * pw(12) + 75152755.0 * pw(13) + 428005675.0 * pw(14));
  }
  throw std::invalid_argument("code rate must be 1/2, 2/3 or 3/4 for the NIST error rate model");
}

double NistErrorRateModel::do_chunk_success_rate(const OfdmMode& mode, double snr, std::uint64_t bits) const {
  const double ber = uncoded_ber(mode.modulation, snr);
  if (ber == 0.0) return 1.0;
  const double pe = std::min(coded_bit_error(ber, mode.code_rate_num, mode.code_rate_den), 1.0);
  return std::pow(1.0 - pe, static_cast<double>(bits));
}

}  // namespace dmpc::netsim::phy
