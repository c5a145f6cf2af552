#pragma once
// Error rate models: the probability that a chunk of `bits` bits sent in `mode` is received
// without error at a constant linear SINR. A frame's success probability is the product
// over its piecewise-constant SINR chunks (interference.hpp), as in ns-3's
// InterferenceHelper.
//
// NistErrorRateModel ports ns-3's NistErrorRateModel (src/wifi/model/nist-error-rate-model.cc;
// the same formulas in ns-3-dev before and after its 3.37 reformatting and in 3.40; Pei
// and Henderson, "Validation of OFDM error rate model in ns-3", Boeing, 2010) for the
// clause 17 modes:
//   uncoded BER   BPSK 0.5 erfc(sqrt(s)); QPSK 0.5 erfc(sqrt(s/2));
//                 M-QAM (sqrt(M) - 1) / (sqrt(M) log2 sqrt(M)) erfc(sqrt(s / (2 (M-1) / 3)))
//                 (ns-3's integer division (2 (M-1)) / 3 is exact for M = 16 and 64);
//   coded         D = sqrt(4 p (1 - p)); Pe = union bound of the rate's weight spectrum
//                 (1/2: 0.5 (36 D^10 + 211 D^12 + ...), 2/3 and 3/4: 1/(2b) (...)), Pe <= 1;
//   chunk         (1 - Pe)^bits; a BER of exactly 0 gives 1.
//
// Not the ns-3 default: YansWifiPhyHelper's constructor (ns-3.3x through 3.40) installs
// TableBasedErrorRateModel (src/wifi/model/table-based-error-rate-model.cc), which maps
// the non-HT OFDM modes onto HT MCS 0..6 (BPSK 1/2 = MCS0, QPSK 1/2 = 1, QPSK 3/4 = 2,
// 16-QAM 1/2 = 3, 16-QAM 3/4 = 4, 64-QAM 2/3 = 5, 64-QAM 3/4 = 6) and looks the SNR
// (rounded to 0.01 dB) up in the AWGN BCC tables of error-rate-tables.cc (32-byte and
// 1458-byte frames, split at 400 bytes, rescaled to the frame size), falling back to
// YansErrorRateModel for BPSK 3/4 (9 Mb/s), which has no MCS. That model and its Yans
// fallback are ported in table_error_rate.hpp (TableErrorRateModel, YansErrorRateModel);
// NIST is the documented alternative ns-3 ships and validates.
#include <cstdint>

#include "dmpc/netsim/phy/ofdm.hpp"

namespace dmpc::netsim::phy {

class ErrorRateModel {
 public:
  virtual ~ErrorRateModel() = default;
  // In [0, 1]. bits == 0 gives 1. sinr_linear >= 0.
  double chunk_success_rate(const OfdmMode& mode, double sinr_linear, std::uint64_t bits) const {
    if (bits == 0) return 1.0;
    return do_chunk_success_rate(mode, sinr_linear, bits);
  }

 private:
  virtual double do_chunk_success_rate(const OfdmMode& mode, double sinr_linear, std::uint64_t bits) const = 0;
};

class NistErrorRateModel final : public ErrorRateModel {
 public:
  // The pieces, public for tests and plots: uncoded BER and the coded bit error bound.
  static double uncoded_ber(Modulation m, double sinr_linear);
  // Pe for a code rate num/den in {1/2, 2/3, 3/4} given the uncoded BER p; throws
  // std::invalid_argument for another rate.
  static double coded_bit_error(double p, std::uint8_t code_rate_num, std::uint8_t code_rate_den);

 private:
  double do_chunk_success_rate(const OfdmMode& mode, double sinr_linear, std::uint64_t bits) const override;
};

}  // namespace dmpc::netsim::phy
