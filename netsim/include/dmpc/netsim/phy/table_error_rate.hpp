#pragma once
// ns-3's default error rate model for the clause 17 OFDM modes, and its fallback.
//
// TableErrorRateModel ports ns-3's TableBasedErrorRateModel (src/wifi/model/
// table-based-error-rate-model.cc; the tables in src/wifi/model/reference/error-rate-tables.cc),
// which YansWifiPhyHelper installs by default (ns-3.3x through 3.40). No 3.37 tree was
// stored; read instead: nsnam/ns-3-dev-git, the tables at commit 2fa2fe5ccc59 (GPL licence
// text and clang-format layout: after 3.37's reformatting, before the SPDX headers) and the
// model at 10f76845f7c7 (a later dev version: dB_u, SPDX); the model in a GNU-style copy from just before 3.37's reformatting (same
// signature, with numRxAntennas and field) and in yukino-js/ns3.40 (a8f41441fcdb). The
// steps below are the same in all three, hence in 3.37. For a chunk of `bits` bits at
// linear SINR s:
//   size      max(1, bits / 8) bytes (integer division: ns-3's nbits / 8);
//   MCS       the non-HT mode's HT MCS: BPSK 1/2 = 0, QPSK 1/2 = 1, QPSK 3/4 = 2,
//             16-QAM 1/2 = 3, 16-QAM 3/4 = 4, 64-QAM 2/3 = 5, 64-QAM 3/4 = 6; no MCS
//             (BPSK 3/4: 9 Mb/s, 4.5 Mb/s at 10 MHz) -> YansErrorRateModel, same bits;
//   table     the AWGN BCC table of 32-byte frames if size < size_threshold (400 bytes),
//             else the 1458-byte one (ns-3's SizeThreshold attribute);
//   SNR       10 log10(s) rounded to 0.01 dB: floor(dB * 100 + 0.5) / 100;
//   PER       the table's PER at exactly that SNR (== on doubles; the tables are in 0.5 dB
//             steps), else 1 below the table's first SNR, 0 above its last, else linear
//             interpolation between the neighbouring entries;
//   rescaled  if size != the table's size: PER = 1 - (1 - PER)^(size / table size)
//             (IEEE 11-14/0803r1), then PER < 1e-5 is taken as 0;
//   result    1 - PER.
// Not ported: the LDPC table (no LDPC in clause 17), the HT/VHT/HE MCSs, the fallback as an
// attribute (it is always Yans here). One difference with ns-3 comes from the interface:
// chunk_success_rate returns 1 for bits == 0 (error_rate.hpp), where ns-3 only does so for a
// zero-duration chunk and rates a sub-bit chunk as a 1-byte frame; success_rate() is ns-3's
// function with that case included.
//
// YansErrorRateModel ports ns-3's YansErrorRateModel (src/wifi/model/yans-error-rate-model.cc;
// the same for non-HT modes in nsnam/ns-3-dev-git at 27cbec52981c, pre-3.37 GNU style, and
// in yukino-js/ns3.40 at a8f41441fcdb): Eb/N0 = s * W / R with W the channel
// width (Hz) and R the coded ("PHY") rate = data rate / code ratio, truncated to an integer
// as ns-3's OfdmPhy::CalculatePhyRate; uncoded BER
//   BPSK   0.5 erfc(sqrt(Eb/N0));
//   M-QAM  z1 = (1 - 1/sqrt(M)) erfc(sqrt(1.5 log2(M) Eb/N0 / (M - 1))),
//          BER = (1 - (1 - z1)^2) / log2(M)   (QPSK is M = 4);
// the event probability P_d of a distance-d error path (hard decisions) as ns-3 writes it:
//   d odd   sum_{i=(d+1)/2}^{d-1} C(d,i) p^i (1-p)^(d-i)   (ns-3 leaves out i = d),
//   d even  sum_{i=d/2+1}^{d-1} C(d,i) p^i (1-p)^(d-i) + 0.5 C(d,d/2) p^(d/2) (1-p)^(d/2);
// bit error bound Pu = min(1, a_dfree P_dfree + a_dfree+1 P_dfree+1) with (dfree, a_dfree,
// a_dfree+1) = (10, 11, 0) for rate 1/2, (5, 8, 31) for 3/4, (6, 1, 16) for 64-QAM 2/3
// (BPSK uses the first term only); success (1 - Pu)^bits, 1 when the BER is exactly 0.
// W is derived from the mode: an OFDM symbol is 80 samples (64 + 16 guard) at the channel's
// sample rate, so W = 80 * data rate / N_DBPS (20 MHz for 802.11a, 10 MHz for 802.11p);
// W / R is then the same at both widths.
//
// Invariants: every rate is in [0, 1]; for a fixed mode and size the table model's success
// is non-decreasing in the SINR (the tables' PERs are non-increasing in SNR); the tables
// (error_rate_tables.cpp) are ns-3's rows MCS 0..6, each from PER 1 down to PER 0 in 0.5 dB
// steps.
#include <cstdint>
#include <optional>
#include <span>

#include "dmpc/netsim/phy/error_rate.hpp"
#include "dmpc/netsim/phy/ofdm.hpp"

namespace dmpc::netsim::phy {

class YansErrorRateModel final : public ErrorRateModel {
 public:
  // The pieces, public for tests and plots.
  // R: data rate / code ratio, truncated (6 Mb/s -> 12'000'000, 54 Mb/s -> 72'000'000).
  static std::uint64_t phy_rate_bps(const OfdmMode& mode);
  // W: 80 * data rate / N_DBPS (20'000'000 for 802.11a, 10'000'000 for 802.11p).
  static std::uint64_t signal_spread_hz(const OfdmMode& mode);
  static double bpsk_ber(double sinr_linear, std::uint64_t signal_spread_hz, std::uint64_t phy_rate_bps);
  static double qam_ber(double sinr_linear, unsigned m, std::uint64_t signal_spread_hz, std::uint64_t phy_rate_bps);
  // P_d above, d in 1..12.
  static double pd(double ber, unsigned d);

 private:
  double do_chunk_success_rate(const OfdmMode& mode, double sinr_linear, std::uint64_t bits) const override;
};

// One row entry of an ns-3 AWGN error table.
struct SnrPer {
  double snr_db;
  double per;
};

enum class BccTable : std::uint8_t { small32, large1458 };
inline constexpr std::uint64_t kBccSmallFrameBytes = 32;
inline constexpr std::uint64_t kBccLargeFrameBytes = 1458;
inline constexpr unsigned kBccTableMcsCount = 7;  // MCS 0..6 ported

// ns-3's AwgnErrorTableBcc32 / AwgnErrorTableBcc1458 row `mcs` (0..6); throws
// std::out_of_range for another MCS.
std::span<const SnrPer> awgn_bcc_table(BccTable table, unsigned mcs);

// The HT MCS whose table stands for a non-HT OFDM mode (list above); nullopt if none.
std::optional<unsigned> table_mcs_for(const OfdmMode& mode);

class TableErrorRateModel final : public ErrorRateModel {
 public:
  static constexpr std::uint64_t kDefaultSizeThresholdBytes = 400;
  // size_threshold_bytes: frames of at least this size use the 1458-byte table (ns-3's
  // SizeThreshold, default 400).
  explicit TableErrorRateModel(std::uint64_t size_threshold_bytes = kDefaultSizeThresholdBytes);
  std::uint64_t size_threshold_bytes() const { return threshold_; }

  // 10 log10(s) rounded to 0.01 dB as ns-3's RoundSnr(.., 2).
  static double rounded_snr_db(double sinr_linear);
  // The table's PER at a rounded SNR: exact entry, 1 below, 0 above, else interpolated.
  static double table_per(std::span<const SnrPer> table, double rounded_snr_db);
  // ns-3's DoGetChunkSuccessRate, bits == 0 included (a 1-byte frame).
  double success_rate(const OfdmMode& mode, double sinr_linear, std::uint64_t bits) const;

 private:
  double do_chunk_success_rate(const OfdmMode& mode, double sinr_linear, std::uint64_t bits) const override {
    return success_rate(mode, sinr_linear, bits);
  }
  std::uint64_t threshold_;
  YansErrorRateModel fallback_;
  // Per table (small32, large1458) and MCS: a linear SINR at and above which the rounded
  // SNR is at least the table's last entry, whose PER is 0, so the success rate is 1.0
  // exactly; the SNR rounding and table search are skipped (most chunks of a frame that is
  // heard well). Set 0.01 dB above the entry, so that a log10 off by an ulp cannot matter.
  // +infinity for a table that does not end at PER 0.
  double sure_[2][kBccTableMcsCount];
};

}  // namespace dmpc::netsim::phy
