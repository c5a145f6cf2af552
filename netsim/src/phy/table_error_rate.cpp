#include "dmpc/netsim/phy/table_error_rate.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace dmpc::netsim::phy {

// ---------------------------------------------------------------------------------------
// YansErrorRateModel (ns-3 src/wifi/model/yans-error-rate-model.cc)

namespace {

// ns-3's Factorial: uint32_t, exact up to 12!.
std::uint32_t factorial(std::uint32_t k) {
  std::uint32_t f = 1;
  for (; k > 0; --k) f *= k;
  return f;
}

// ns-3's Binomial(k, p, n): the coefficient in integer arithmetic (exact), then the powers.
double binomial(std::uint32_t k, double p, std::uint32_t n) {
  return static_cast<double>(factorial(n) / (factorial(k) * factorial(n - k))) * std::pow(p, static_cast<double>(k)) *
         std::pow(1 - p, static_cast<double>(n - k));
}

// GetFecQamBer: (1 - min(1, a P_dfree + a1 P_dfree+1))^bits, 1 for a BER of exactly 0;
// GetFecBpskBer is the same with the first term only (second_term false).
double fec_success(double ber, std::uint64_t bits, unsigned dfree, unsigned adfree, unsigned adfree_plus_one,
                   bool second_term) {
  if (ber == 0.0) return 1.0;
  double pmu = adfree * YansErrorRateModel::pd(ber, dfree);
  if (second_term) pmu += adfree_plus_one * YansErrorRateModel::pd(ber, dfree + 1);
  pmu = std::min(pmu, 1.0);
  return std::pow(1 - pmu, static_cast<double>(bits));
}

}  // namespace

std::uint64_t YansErrorRateModel::phy_rate_bps(const OfdmMode& mode) {
  // OfdmPhy::CalculatePhyRate: dataRate / GetCodeRatio(codeRate), converted to uint64_t.
  const double ratio = static_cast<double>(mode.code_rate_num) / static_cast<double>(mode.code_rate_den);
  return static_cast<std::uint64_t>(static_cast<double>(mode.data_rate_bps) / ratio);
}

std::uint64_t YansErrorRateModel::signal_spread_hz(const OfdmMode& mode) {
  return 80 * mode.data_rate_bps / mode.n_dbps;
}

double YansErrorRateModel::bpsk_ber(double snr, std::uint64_t w, std::uint64_t r) {
  const double ebno = snr * static_cast<double>(w) / static_cast<double>(r);
  return 0.5 * std::erfc(std::sqrt(ebno));
}

double YansErrorRateModel::qam_ber(double snr, unsigned m, std::uint64_t w, std::uint64_t r) {
  const double ebno = snr * static_cast<double>(w) / static_cast<double>(r);
  const double md = static_cast<double>(m);
  const double z = std::sqrt((1.5 * std::log2(md) * ebno) / (md - 1.0));
  const double z1 = (1.0 - 1.0 / std::sqrt(md)) * std::erfc(z);
  const double z2 = 1 - std::pow(1 - z1, 2);
  return z2 / std::log2(md);
}

double YansErrorRateModel::pd(double ber, unsigned d) {
  if (d == 0 || d > 12) throw std::invalid_argument("YansErrorRateModel::pd: d must be in 1..12");
  double pd = 0;
  if (d % 2 == 1) {
    // CalculatePdOdd: i from (d + 1) / 2 to d - 1 (ns-3's loop stops before d).
    for (unsigned i = (d + 1) / 2; i < d; ++i) pd += binomial(i, ber, d);
  } else {
    // CalculatePdEven
    for (unsigned i = d / 2 + 1; i < d; ++i) pd += binomial(i, ber, d);
    pd += 0.5 * binomial(d / 2, ber, d);
  }
  return pd;
}

double YansErrorRateModel::do_chunk_success_rate(const OfdmMode& mode, double snr, std::uint64_t bits) const {
  const std::uint64_t w = signal_spread_hz(mode);
  const std::uint64_t r = phy_rate_bps(mode);
  const bool half = mode.code_rate_num == 1 && mode.code_rate_den == 2;
  switch (mode.modulation) {
    case Modulation::bpsk:
      return half ? fec_success(bpsk_ber(snr, w, r), bits, 10, 11, 0, false)
                  : fec_success(bpsk_ber(snr, w, r), bits, 5, 8, 0, false);
    case Modulation::qpsk:
    case Modulation::qam16: {
      const double ber = qam_ber(snr, constellation_size(mode.modulation), w, r);
      return half ? fec_success(ber, bits, 10, 11, 0, true) : fec_success(ber, bits, 5, 8, 31, true);
    }
    case Modulation::qam64: {
      const double ber = qam_ber(snr, 64, w, r);
      if (mode.code_rate_num == 2 && mode.code_rate_den == 3) return fec_success(ber, bits, 6, 1, 16, true);
      if (mode.code_rate_num == 5 && mode.code_rate_den == 6) return fec_success(ber, bits, 4, 14, 69, true);
      return fec_success(ber, bits, 5, 8, 31, true);
    }
  }
  return 0;
}

// ---------------------------------------------------------------------------------------
// TableErrorRateModel (ns-3 src/wifi/model/table-based-error-rate-model.cc)

namespace {
constexpr double kSnrPrecision = 2;       // ns-3's SNR_PRECISION (decimal digits)
constexpr double kPerPrecision = 1e-5;    // ns-3's TABLED_BASED_ERROR_MODEL_PRECISION
}  // namespace

std::optional<unsigned> table_mcs_for(const OfdmMode& mode) {
  const unsigned num = mode.code_rate_num, den = mode.code_rate_den;
  const bool r12 = num == 1 && den == 2, r34 = num == 3 && den == 4, r23 = num == 2 && den == 3;
  switch (mode.modulation) {
    case Modulation::bpsk:
      if (r12) return 0u;
      return std::nullopt;  // no MCS uses BPSK 3/4
    case Modulation::qpsk:
      if (r12) return 1u;
      if (r34) return 2u;
      return std::nullopt;
    case Modulation::qam16:
      if (r12) return 3u;
      if (r34) return 4u;
      return std::nullopt;
    case Modulation::qam64:
      if (r23) return 5u;
      if (r34) return 6u;
      return std::nullopt;
  }
  return std::nullopt;
}

TableErrorRateModel::TableErrorRateModel(std::uint64_t size_threshold_bytes) : threshold_(size_threshold_bytes) {
  for (const BccTable t : {BccTable::small32, BccTable::large1458})
    for (unsigned mcs = 0; mcs < kBccTableMcsCount; ++mcs) {
      const SnrPer last = awgn_bcc_table(t, mcs).back();
      sure_[t == BccTable::small32 ? 0 : 1][mcs] =
          last.per == 0.0 ? std::pow(10.0, (last.snr_db + 0.01) / 10.0) : std::numeric_limits<double>::infinity();
    }
}

double TableErrorRateModel::rounded_snr_db(double sinr_linear) {
  // RatioToDb, then RoundSnr(snr, SNR_PRECISION).
  const double db = 10.0 * std::log10(sinr_linear);
  const double multiplier = std::round(std::pow(10.0, kSnrPrecision));
  return std::floor(db * multiplier + 0.5) / multiplier;
}

double TableErrorRateModel::table_per(std::span<const SnrPer> table, double rounded) {
  const auto it = std::find_if(table.begin(), table.end(), [&](const SnrPer& e) { return e.snr_db == rounded; });
  if (it != table.end()) return it->per;
  const double min_snr = table.front().snr_db;
  const double max_snr = table.back().snr_db;
  if (rounded < min_snr) return 1.0;
  if (rounded > max_snr) return 0.0;
  double a = 0.0, b = 0.0, previous = 0.0, next = 0.0;
  for (const SnrPer& e : table) {
    if (e.snr_db < rounded) {
      previous = e.snr_db;
      a = e.per;
    } else {
      next = e.snr_db;
      b = e.per;
      break;
    }
  }
  return a + (rounded - previous) * (b - a) / (next - previous);
}

double TableErrorRateModel::success_rate(const OfdmMode& mode, double snr, std::uint64_t bits) const {
  const std::uint64_t size = std::max<std::uint64_t>(1, bits / 8);
  const auto mcs = table_mcs_for(mode);
  if (!mcs) return fallback_.chunk_success_rate(mode, snr, bits);
  const bool small = size < threshold_;
  if (snr >= sure_[small ? 0 : 1][*mcs]) return 1.0;  // the rounded SNR is past the table's PER 0
  const double rounded = rounded_snr_db(snr);
  double per = table_per(awgn_bcc_table(small ? BccTable::small32 : BccTable::large1458, *mcs), rounded);
  const std::uint64_t table_size = small ? kBccSmallFrameBytes : kBccLargeFrameBytes;
  if (size != table_size) {
    // IEEE 11-14/0803r1 (Packet Length for Box 0 Calibration)
    per = 1.0 - std::pow(1 - per, static_cast<double>(size) / static_cast<double>(table_size));
  }
  if (per < kPerPrecision) per = 0.0;
  return 1.0 - per;
}

}  // namespace dmpc::netsim::phy
