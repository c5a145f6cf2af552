// Tests of the physical layer models (dmpc::netsim::phy): path loss against hand values,
// keyed shadowing and fading, 802.11 OFDM airtime and IFS, the NIST error rate model,
// interference chunks, and the per-node reception state machine.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "dmpc/core/rng.hpp"
#include "dmpc/netsim/phy/error_rate.hpp"
#include "dmpc/netsim/phy/fading.hpp"
#include "dmpc/netsim/phy/interference.hpp"
#include "dmpc/netsim/phy/ofdm.hpp"
#include "dmpc/netsim/phy/path_loss.hpp"
#include "dmpc/netsim/phy/reception.hpp"
#include "dmpc/netsim/phy/shadowing.hpp"
#include "dmpc/netsim/phy/units.hpp"

using namespace dmpc;
using namespace dmpc::netsim;
using namespace dmpc::netsim::phy;
using namespace dmpc::literals;

namespace {
Time at(Duration d) { return Time{} + d; }

// The message of the std::invalid_argument that f throws ("" if it does not throw).
template <class F>
std::string invalid_argument_of(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}
}  // namespace

// ---------------------------------------------------------------------------------------
// Units

TEST(Units, ConversionsAreInversesAndZeroDbmIsOneMilliwatt) {
  EXPECT_DOUBLE_EQ(dbm_to_w(0.0), 1e-3);
  EXPECT_DOUBLE_EQ(dbm_to_w(30.0), 1.0);
  EXPECT_NEAR(w_to_dbm(dbm_to_w(-93.5)), -93.5, 1e-12);
  EXPECT_DOUBLE_EQ(db_to_ratio(10.0), 10.0);
  EXPECT_NEAR(ratio_to_db(db_to_ratio(4.0)), 4.0, 1e-12);
}

TEST(Units, ThermalNoiseIsNs3sFloorFor20MhzAnd7dbNoiseFigure) {
  // k T B = 1.3803e-23 * 290 * 20e6 = 8.005740e-14 W = -100.96599 dBm; + 7 dB = -93.96599 dBm.
  EXPECT_NEAR(w_to_dbm(thermal_noise_w(20e6, 0.0)), -100.96599, 1e-4);
  EXPECT_NEAR(w_to_dbm(thermal_noise_w(20e6, 7.0)), -93.96599, 1e-4);
  // Half the bandwidth: 3.0103 dB less.
  EXPECT_NEAR(w_to_dbm(thermal_noise_w(10e6, 7.0)), -93.96599 - 3.0103, 1e-4);
}

// ---------------------------------------------------------------------------------------
// Path loss

TEST(PathLoss, FriisEqualsTheFreeSpaceFormulaAt5GHz) {
  // lambda = 299792458 / 5.15e9 = 0.0582121 m; L = 20 log10(4 pi d / lambda):
  // d = 1 m: 46.68393 dB (ns-3's LogDistance default 46.6777 is the same with c = 3e8);
  // d = 100 m: 86.68393 dB; with a 3 dB system loss: 89.68393 dB.
  FriisPathLoss friis(5.15e9);
  EXPECT_NEAR(friis.loss_db(1.0), 46.68393, 1e-4);
  EXPECT_NEAR(friis.loss_db(100.0), 86.68393, 1e-4);
  EXPECT_NEAR(FriisPathLoss(5.15e9, 3.0).loss_db(100.0), 89.68393, 1e-4);
}

TEST(PathLoss, FriisReturnsTheMinimumLossAtZeroDistanceAndBelowIt) {
  // ns-3: d <= 0 gives MinLoss; otherwise max(L, MinLoss). At 0.01 m L = 6.68 dB < 10 dB.
  FriisPathLoss friis(5.15e9, 0.0, 10.0);
  EXPECT_DOUBLE_EQ(friis.loss_db(0.0), 10.0);
  EXPECT_DOUBLE_EQ(friis.loss_db(0.01), 10.0);
  EXPECT_NEAR(friis.loss_db(100.0), 86.68393, 1e-4);
  EXPECT_DOUBLE_EQ(FriisPathLoss(5.15e9).loss_db(0.0), 0.0);
}

TEST(PathLoss, LogDistanceAddsTenNLog10OfTheDistanceRatioAndHoldsTheReferenceLossBelowIt) {
  // n = 3, d0 = 1 m, L0 = 46.6777 dB: at 100 m 46.6777 + 30 * 2 = 106.6777 dB; at 0.5 m and
  // at 1 m exactly L0 (ns-3 returns the reference loss for d <= d0).
  LogDistancePathLoss ld(3.0, 1.0, 46.6777);
  EXPECT_NEAR(ld.loss_db(100.0), 106.6777, 1e-9);
  EXPECT_DOUBLE_EQ(ld.loss_db(0.5), 46.6777);
  EXPECT_DOUBLE_EQ(ld.loss_db(1.0), 46.6777);
  EXPECT_DOUBLE_EQ(ld.loss_db(0.0), 46.6777);
}

TEST(PathLoss, TwoRayGroundIsFriisBelowTheCrossoverAndFourthPowerBeyond) {
  // ht = hr = 1.5 m at 5.15 GHz: dCross = 4 pi 2.25 / 0.0582121 = 485.712 m.
  // 100 m < dCross: Friis, 86.68393 dB. 1000 m: 40 log10(1000) - 20 log10(2.25) = 112.95635 dB.
  // Below MinDistance (0.5 m): 0 dB, as ns-3.
  TwoRayGroundPathLoss tr(5.15e9, 1.5, 1.5);
  EXPECT_NEAR(tr.crossover_distance_m(), 485.712, 1e-3);
  EXPECT_NEAR(tr.loss_db(100.0), 86.68393, 1e-4);
  EXPECT_NEAR(tr.loss_db(1000.0), 112.95635, 1e-4);
  EXPECT_DOUBLE_EQ(tr.loss_db(0.3), 0.0);
}

TEST(PathLoss, ConstructorsRefuseImpossibleValuesNamingTheField) {
  EXPECT_NE(invalid_argument_of([] { FriisPathLoss(0.0); }).find("frequency_hz"), std::string::npos);
  EXPECT_NE(invalid_argument_of([] { FriisPathLoss(5e9, NAN); }).find("system_loss_db"), std::string::npos);
  EXPECT_NE(invalid_argument_of([] { LogDistancePathLoss(0.5, 1.0, 40.0); }).find("exponent"), std::string::npos);
  EXPECT_NE(invalid_argument_of([] { LogDistancePathLoss(3.0, 0.0, 40.0); }).find("reference_distance_m"),
            std::string::npos);
  EXPECT_NE(invalid_argument_of([] { LogDistancePathLoss(3.0, 1.0, INFINITY); }).find("reference_loss_db"),
            std::string::npos);
  EXPECT_NE(invalid_argument_of([] { TwoRayGroundPathLoss(5e9, -1.0, 1.5); }).find("height_tx_m"),
            std::string::npos);
  EXPECT_NE(invalid_argument_of([] { TwoRayGroundPathLoss(5e9, 1.5, 0.0); }).find("height_rx_m"),
            std::string::npos);
  EXPECT_NE(invalid_argument_of([] { FriisPathLoss(5e9).loss_db(-1.0); }).find("distance_m"), std::string::npos);
}

// ---------------------------------------------------------------------------------------
// Shadowing

TEST(Shadowing, IsSymmetricAndStableAcrossInstances) {
  LogNormalShadowing a(8.0, 42), b(8.0, 42);
  EXPECT_EQ(a.loss_db(3, 7), a.loss_db(7, 3));
  EXPECT_EQ(a.loss_db(3, 7), b.loss_db(3, 7));
  EXPECT_NE(a.loss_db(3, 7), a.loss_db(3, 8));
  EXPECT_NE(a.loss_db(3, 7), LogNormalShadowing(8.0, 43).loss_db(3, 7));
  EXPECT_EQ(LogNormalShadowing(0.0, 42).loss_db(3, 7), 0.0);
}

TEST(Shadowing, DoesNotDependOnTheOrderOfQueries) {
  LogNormalShadowing fwd(6.0, 7), rev(6.0, 7);
  std::vector<double> f, r;
  for (NodeId i = 0; i < 20; ++i) f.push_back(fwd.loss_db(i, i + 1));
  for (NodeId i = 19; i >= 0; --i) r.push_back(rev.loss_db(i + 1, i));
  for (std::size_t k = 0; k < f.size(); ++k) EXPECT_EQ(f[k], r[f.size() - 1 - k]);
}

TEST(Shadowing, HasZeroMeanAndTheGivenSigmaOverManyPairs) {
  // N = 100 x 100 = 10000 pairs, sigma = 8 dB: the sample mean has sd 8 / 100 = 0.08 and
  // the sample sd has sd about sigma / sqrt(2N) = 0.057; tolerances are 5 sd: 0.4 and 0.28.
  LogNormalShadowing s(8.0, 1234);
  double sum = 0, sum2 = 0;
  int n = 0;
  for (NodeId a = 0; a < 100; ++a)
    for (NodeId b = 100; b < 200; ++b) {
      const double x = s.loss_db(a, b);
      sum += x;
      sum2 += x * x;
      ++n;
    }
  const double mean = sum / n;
  const double sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 0.0, 0.4);
  EXPECT_NEAR(sd, 8.0, 0.28);
}

// ---------------------------------------------------------------------------------------
// Fading

namespace {
struct Moments {
  double mean, var;
};
Moments fading_moments(const Fading& f, int n) {
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; ++i) {
    const double g = f.power_gain({99, 1, 2, static_cast<std::uint64_t>(i)});
    sum += g;
    sum2 += g * g;
  }
  const double mean = sum / n;
  return {mean, sum2 / n - mean * mean};
}
constexpr int kFadingDraws = 200'000;
}  // namespace

TEST(Fading, NoFadingIsUnitGain) { EXPECT_EQ(NoFading().power_gain({1, 2, 3, 4}), 1.0); }

TEST(Fading, RayleighPowerHasUnitMeanAndUnitVariance) {
  // G ~ Exp(1): mean 1, var 1, central 4th moment 9. With N = 200000: sd(mean) =
  // sqrt(1/N) = 0.00224, sd(var) ~ sqrt((9 - 1)/N) = 0.00632; tolerances 5 sd.
  const auto m = fading_moments(RayleighFading(), kFadingDraws);
  EXPECT_NEAR(m.mean, 1.0, 5 * 0.00224);
  EXPECT_NEAR(m.var, 1.0, 5 * 0.00632);
}

TEST(Fading, NakagamiPowerHasUnitMeanAndVarianceOneOverM) {
  // G ~ Gamma(m, 1/m): mean 1, var 1/m, central 4th moment 3 m (m + 2) / m^4.
  // m = 2: var 0.5, mu4 1.5: sd(mean) = sqrt(0.5/N) = 0.00158, sd(var) ~ sqrt((1.5 - 0.25)/N) = 0.0025.
  const auto m2 = fading_moments(NakagamiFading(2.0), kFadingDraws);
  EXPECT_NEAR(m2.mean, 1.0, 5 * 0.00158);
  EXPECT_NEAR(m2.var, 0.5, 5 * 0.0025);
  // m = 0.6 (the m < 1 boost): var 1.6667, mu4 36.11: sd(mean) = 0.00289, sd(var) ~ sqrt(33.33/N) = 0.0129.
  const auto m06 = fading_moments(NakagamiFading(0.6), kFadingDraws);
  EXPECT_NEAR(m06.mean, 1.0, 5 * 0.00289);
  EXPECT_NEAR(m06.var, 1.0 / 0.6, 5 * 0.0129);
}

TEST(Fading, DrawsAreKeyedByFrameAndDirection) {
  NakagamiFading f(1.5);
  EXPECT_EQ(f.power_gain({5, 1, 2, 10}), f.power_gain({5, 1, 2, 10}));
  EXPECT_NE(f.power_gain({5, 1, 2, 10}), f.power_gain({5, 1, 2, 11}));
  EXPECT_NE(f.power_gain({5, 1, 2, 10}), f.power_gain({5, 2, 1, 10}));
  EXPECT_NE(f.power_gain({5, 1, 2, 10}), f.power_gain({6, 1, 2, 10}));
  EXPECT_THROW(NakagamiFading(0.4), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------
// OFDM timing

TEST(Ofdm, EveryModesRateIsItsDataBitsPerSymbolOverTheSymbolDuration) {
  for (const OfdmStandard* s : {&standard_80211a(), &standard_80211p()})
    for (const auto& m : s->modes)
      EXPECT_EQ(m.data_rate_bps * static_cast<std::uint64_t>(s->timing.symbol.ns()),
                static_cast<std::uint64_t>(m.n_dbps) * 1'000'000'000ULL)
          << s->name << " " << m.name;
}

TEST(Ofdm, LookupByRateFindsOnlyTheStandardsRates) {
  ASSERT_TRUE(standard_80211a().mode_for_rate(54'000'000));
  EXPECT_EQ(standard_80211a().mode_for_rate(54'000'000)->modulation, Modulation::qam64);
  EXPECT_FALSE(standard_80211a().mode_for_rate(27'000'000));
  EXPECT_FALSE(standard_80211p().mode_for_rate(54'000'000));
  ASSERT_TRUE(standard_80211p().mode_for_rate(4'500'000));
  EXPECT_EQ(standard_80211p().mode_for_rate(4'500'000)->code_rate_den, 4);
  EXPECT_EQ(standard_80211p().header_mode().data_rate_bps, 3'000'000u);
}

TEST(Airtime, EqualsTheStandardsFormulaFor80211aAt6Mbps) {
  // T = 16 + 4 + ceil((22 + 8 B) / 24) * 4 us.
  //   14 B: 134 / 24 = 5.58 -> 6 symbols -> 20 + 24 = 44 us (ns-3's 11a AckTxTime)
  //  100 B: 822 / 24 = 34.25 -> 35 -> 20 + 140 = 160 us
  // 1500 B: 12022 / 24 = 500.9 -> 501 -> 20 + 2004 = 2024 us
  const auto& s = standard_80211a();
  const auto m = *s.mode_for_rate(6'000'000);
  EXPECT_EQ(airtime(m, s.timing, 14), 44_us);
  EXPECT_EQ(airtime(m, s.timing, 100), 160_us);
  EXPECT_EQ(airtime(m, s.timing, 1500), 2024_us);
}

TEST(Airtime, EqualsTheStandardsFormulaFor80211aAt12Mbps) {
  // N_DBPS 48: 14 B 134/48 -> 3 -> 32 us; 100 B 822/48 = 17.1 -> 18 -> 92 us;
  // 1500 B 12022/48 = 250.5 -> 251 -> 1024 us.
  const auto& s = standard_80211a();
  const auto m = *s.mode_for_rate(12'000'000);
  EXPECT_EQ(airtime(m, s.timing, 14), 32_us);
  EXPECT_EQ(airtime(m, s.timing, 100), 92_us);
  EXPECT_EQ(airtime(m, s.timing, 1500), 1024_us);
}

TEST(Airtime, EqualsTheStandardsFormulaFor80211aAt24Mbps) {
  // N_DBPS 96: 14 B 134/96 -> 2 -> 28 us; 100 B 822/96 = 8.6 -> 9 -> 56 us;
  // 1500 B 12022/96 = 125.2 -> 126 -> 524 us.
  const auto& s = standard_80211a();
  const auto m = *s.mode_for_rate(24'000'000);
  EXPECT_EQ(airtime(m, s.timing, 14), 28_us);
  EXPECT_EQ(airtime(m, s.timing, 100), 56_us);
  EXPECT_EQ(airtime(m, s.timing, 1500), 524_us);
}

TEST(Airtime, EqualsTheStandardsFormulaFor80211pAt6Mbps) {
  // 10 MHz, QPSK 1/2, N_DBPS 48, symbol 8 us, preamble 32 + SIGNAL 8 = 40 us:
  // 14 B -> 3 symbols -> 64 us; 100 B -> 18 -> 184 us; 1500 B -> 251 -> 2048 us.
  const auto& s = standard_80211p();
  const auto m = *s.mode_for_rate(6'000'000);
  EXPECT_EQ(airtime(m, s.timing, 14), 64_us);
  EXPECT_EQ(airtime(m, s.timing, 100), 184_us);
  EXPECT_EQ(airtime(m, s.timing, 1500), 2048_us);
}

TEST(Ifs, DifsAifsAndEifsFollowTheStandardAndNs3) {
  // 11a: DIFS = 16 + 2*9 = 34 us; AIFS[3] = 16 + 27 = 43 us;
  //      EIFS = SIFS + DIFS + ACK@6 = 16 + 34 + 44 = 94 us.
  // 11p: DIFS = 32 + 2*13 = 58 us; ACK@3 Mb/s = 40 + 6*8 = 88 us (ns-3's 10 MHz AckTxTime);
  //      EIFS = 32 + 58 + 88 = 178 us.
  EXPECT_EQ(difs(standard_80211a().timing), 34_us);
  EXPECT_EQ(aifs(standard_80211a().timing, 3), 43_us);
  EXPECT_EQ(eifs(standard_80211a()), 94_us);
  EXPECT_EQ(difs(standard_80211p().timing), 58_us);
  EXPECT_EQ(airtime(standard_80211p().header_mode(), standard_80211p().timing, kAckBytes), 88_us);
  EXPECT_EQ(eifs(standard_80211p()), 178_us);
}

// ---------------------------------------------------------------------------------------
// NIST error rate model

TEST(NistErrorRate, SuccessIsMonotoneInSinrForEveryMode) {
  NistErrorRateModel nist;
  for (const auto& m : standard_80211a().modes) {
    double last = 0;
    for (double db = -5; db <= 35; db += 0.25) {
      const double p = nist.chunk_success_rate(m, db_to_ratio(db), 1000);
      EXPECT_GE(p, last) << m.name << " at " << db << " dB";
      EXPECT_LE(p, 1.0);
      last = p;
    }
    EXPECT_GT(last, 0.999) << m.name;
  }
}

TEST(NistErrorRate, EqualsTheHandComputedValues) {
  // p = uncoded BER, D = sqrt(4 p (1 - p)), Pe = the code's union bound, CSR = (1 - Pe)^bits
  // (values computed from ns-3's formulas with Python's math.erfc):
  //   BPSK 1/2, 4 dB, 8000 bits: p = 0.5 erfc(sqrt(2.5119)) = 0.0125008, Pe = 7.62025e-6, CSR = 0.940859
  //   BPSK 1/2, 2 dB, 1000 bits: p = 0.0375061, Pe = 0.00876921, CSR = 1.49549e-4
  //   QPSK 1/2, 6 dB, 1000 bits: p = 0.5 erfc(sqrt(3.98107/2)) = 0.0230071, CSR = 0.776406
  //   QPSK 3/4, 9 dB, 1000 bits: p = 0.00241331, Pe = 1.50828e-4, CSR = 0.859986
  //   16-QAM 1/2, 12 dB, 1000 bits: p = 3/8 erfc(sqrt(15.8489/10)) = 0.0281296, CSR = 0.383811
  //   64-QAM 3/4, 21 dB, 1000 bits: p = 7/24 erfc(sqrt(125.893/42)) = 0.00418467, CSR = 0.351533
  //   BPSK 1/2, 0 dB: Pe clamps to 1, CSR = 0.
  NistErrorRateModel nist;
  const auto& a = standard_80211a();
  const auto mode = [&](std::uint64_t mbps) { return *a.mode_for_rate(mbps * 1'000'000); };
  EXPECT_NEAR(NistErrorRateModel::uncoded_ber(Modulation::bpsk, db_to_ratio(4)), 0.0125008180, 1e-9);
  EXPECT_NEAR(NistErrorRateModel::coded_bit_error(0.0375061283589, 1, 2), 0.00876921036, 1e-10);
  EXPECT_NEAR(nist.chunk_success_rate(mode(6), db_to_ratio(4), 8000), 0.9408587971, 1e-8);
  EXPECT_NEAR(nist.chunk_success_rate(mode(6), db_to_ratio(2), 1000), 1.4954904e-4, 1e-10);
  EXPECT_NEAR(nist.chunk_success_rate(mode(12), db_to_ratio(6), 1000), 0.7764062932, 1e-8);
  EXPECT_NEAR(nist.chunk_success_rate(mode(18), db_to_ratio(9), 1000), 0.8599861669, 1e-8);
  EXPECT_NEAR(nist.chunk_success_rate(mode(24), db_to_ratio(12), 1000), 0.3838108342, 1e-8);
  EXPECT_NEAR(nist.chunk_success_rate(mode(54), db_to_ratio(21), 1000), 0.3515330253, 1e-8);
  EXPECT_EQ(nist.chunk_success_rate(mode(6), 1.0, 1000), 0.0);
  EXPECT_EQ(nist.chunk_success_rate(mode(6), 1.0, 0), 1.0);
}

// ---------------------------------------------------------------------------------------
// Interference

TEST(Interference, BitsPerChunkAreTheFloorOfRateTimesDuration) {
  // 4 us at 6 Mb/s = 24 bits exactly; 1 ns at 54 Mb/s = 0.054 -> 0; 10 s at 54 Mb/s = 5.4e8.
  EXPECT_EQ(bits_in(6'000'000, 4_us), 24u);
  EXPECT_EQ(bits_in(54'000'000, 1_ns), 0u);
  EXPECT_EQ(bits_in(54'000'000, 10_s), 540'000'000u);
  EXPECT_EQ(bits_in(4'500'000, 3_us), 13u);  // 13.5 -> 13
}

namespace {
// Three overlapping signals, noise N = 1e-10 W:
//   A [0, 100) us 1e-9 W;  B [20, 60) us 1e-10 W;  C [40, 120) us 3e-10 W.
Interference three_frames() {
  Interference i(1e-10);
  i.add(1, at(0_us), at(100_us), 1e-9);
  i.add(2, at(20_us), at(60_us), 1e-10);
  i.add(3, at(40_us), at(120_us), 3e-10);
  return i;
}
}  // namespace

TEST(Interference, ChunksOfAThreeFrameOverlapAreWorkedByHand) {
  // A's SINR: [0,20) 1e-9 / 1e-10 = 10; [20,40) 1e-9 / (1e-10 + 1e-10) = 5;
  // [40,60) 1e-9 / (1e-10 + 1e-10 + 3e-10) = 2; [60,100) 1e-9 / (1e-10 + 3e-10) = 2.5.
  auto i = three_frames();
  const auto a = i.sinr_chunks(1, at(0_us), at(100_us));
  ASSERT_EQ(a.size(), 4u);
  const Duration starts[] = {0_us, 20_us, 40_us, 60_us}, ends[] = {20_us, 40_us, 60_us, 100_us};
  const double sinr[] = {10, 5, 2, 2.5};
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_EQ(a[k].start, at(starts[k]));
    EXPECT_EQ(a[k].end, at(ends[k]));
    EXPECT_NEAR(a[k].sinr, sinr[k], 1e-12);
  }
  EXPECT_NEAR(i.min_sinr(1), 2.0, 1e-12);
  // C: [40,60) 3e-10 / (1e-10 + 1e-9 + 1e-10) = 0.25; [60,100) 3e-10 / 1.1e-9 = 0.272727;
  // [100,120) 3e-10 / 1e-10 = 3.
  const auto c = i.sinr_chunks(3, at(0_us), at(200_us));
  ASSERT_EQ(c.size(), 3u);
  EXPECT_NEAR(c[0].sinr, 0.25, 1e-12);
  EXPECT_NEAR(c[1].sinr, 3.0 / 11.0, 1e-12);
  EXPECT_NEAR(c[2].sinr, 3.0, 1e-12);
  // A sub-window clips the chunks: [30, 50) is [30,40) at 5 and [40,50) at 2.
  const auto w = i.sinr_chunks(1, at(30_us), at(50_us));
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(w[0].start, at(30_us));
  EXPECT_NEAR(w[1].sinr, 2.0, 1e-12);
}

TEST(Interference, FrameSuccessIsTheProductOverTheSignalFieldAndThePayloadChunks) {
  // A at 6 Mb/s under 802.11a: SIGNAL [16, 20) us at SINR 10 -> 24 bits of BPSK 1/2;
  // payload [20, 100): [20,40) SINR 5, 120 bits; [40,60) SINR 2, 120 bits; [60,100) SINR
  // 2.5, 240 bits. The preamble [0, 16) is not counted (ns-3 checks only the L-SIG).
  // By the NIST formulas: header 1.0 (to double precision); payload 0.99999999934 *
  // 0.97209466 * 0.99803212 = 0.97018169.
  auto i = three_frames();
  NistErrorRateModel nist;
  const auto& s = standard_80211a();
  const auto m6 = s.header_mode();
  const auto r = frame_success(i, 1, m6, s, nist);
  EXPECT_DOUBLE_EQ(r.header, nist.chunk_success_rate(m6, 10, 24));
  EXPECT_DOUBLE_EQ(r.payload, nist.chunk_success_rate(m6, 5, 120) * nist.chunk_success_rate(m6, 2, 120) *
                                  nist.chunk_success_rate(m6, 2.5, 240));
  EXPECT_NEAR(r.header, 1.0, 1e-12);
  EXPECT_NEAR(r.payload, 0.9701816895, 1e-9);
}

TEST(Interference, EnergyAndTheTimeItDropsBelowAThreshold) {
  // Total power: at 50 us A + B + C = 1.4e-9 W; it stays >= 1.05e-9 W through 20..100 us
  // (1.1, 1.4, 1.3 nW) and drops to 3e-10 W when A ends at 100 us.
  auto i = three_frames();
  EXPECT_NEAR(i.energy_w(at(50_us)), 1.4e-9, 1e-21);
  EXPECT_NEAR(i.energy_w(at(100_us)), 3e-10, 1e-21);  // A is off at its end
  EXPECT_EQ(i.energy_below_at(1.2e-9, at(0_us)), at(0_us));
  EXPECT_EQ(i.energy_below_at(1.05e-9, at(20_us)), at(100_us));
  EXPECT_EQ(i.energy_below_at(1e-12, at(20_us)), at(120_us));
  // Just before 40 us only B interferes with A (C starts at 40 and is not counted yet).
  EXPECT_NEAR(i.interference_before_w(at(40_us), 1), 1e-10, 1e-22);
  i.prune(at(60_us));
  EXPECT_EQ(i.size(), 2u);
  EXPECT_EQ(i.find(2), nullptr);
}

TEST(Interference, RefusesADuplicateOrABackwardSignal) {
  Interference i(1e-12);
  i.add(1, at(0_us), at(10_us), 1e-9);
  EXPECT_THROW(i.add(1, at(5_us), at(10_us), 1e-9), std::invalid_argument);
  EXPECT_THROW(i.add(2, at(5_us), at(4_us), 1e-9), std::invalid_argument);
  EXPECT_THROW(i.sinr_chunks(9, at(0_us), at(1_us)), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------
// Reception

namespace {
// 802.11a, NF 7 dB: noise floor -93.966 dBm. 100-byte frames at 6 Mb/s last 160 us.
struct Rx {
  const OfdmStandard& s = standard_80211a();
  OfdmMode m6 = s.header_mode();
  PhyReceiver phy;
  explicit Rx(PhyConfig c = {}) : phy(c, standard_80211a(), std::make_shared<NistErrorRateModel>()) {}
  // u = 0.5 unless said: the caller's keyed uniform for the frame.
  StartDecision start(SignalId id, Duration t0, double dbm, Duration len = 160_us, double u = 0.5) {
    return phy.on_signal_start(id, at(t0), at(t0 + len), dbm, m6, 100, u);
  }
};
PhyConfig with_capture() {
  PhyConfig c;
  c.capture_enabled = true;
  return c;
}
}  // namespace

TEST(Reception, ALoneFrameWellAboveTheNoiseIsDelivered) {
  // -70 dBm over a -93.97 dBm floor: SNR 24 dB, success ~1 at 6 Mb/s.
  Rx rx;
  EXPECT_EQ(rx.start(1, 0_us, -70, 160_us, 0.999), StartDecision::detecting);
  const auto o = rx.phy.on_signal_end(1, at(160_us));
  EXPECT_EQ(o.reason, RxReason::delivered);
  EXPECT_FALSE(o.detected);
  EXPECT_NEAR(o.min_sinr_db, 23.966, 1e-3);
  EXPECT_GT(o.success_probability, 0.999999);
  EXPECT_EQ(o.bytes, 100u);
}

TEST(Reception, ALoneFrameBelowTheSensitivityIsOnlyEnergy) {
  Rx rx;
  EXPECT_EQ(rx.start(1, 0_us, -105), StartDecision::below_sensitivity);
  EXPECT_FALSE(rx.phy.locked());
  EXPECT_EQ(rx.phy.on_signal_end(1, at(160_us)).reason, RxReason::below_sensitivity);
}

TEST(Reception, AFrameBelowThePreambleMinimumRssiNeverLocksAndCountsAsBelowSensitivity) {
  // -90 dBm: above the -101 dBm sensitivity but below the -82 dBm preamble RSSI minimum, so
  // it would fail even alone.
  Rx rx;
  EXPECT_EQ(rx.start(1, 0_us, -90), StartDecision::detecting);
  EXPECT_FALSE(rx.phy.cca_busy(at(5_us)));
  EXPECT_FALSE(rx.phy.locked());
  const auto o = rx.phy.on_signal_end(1, at(160_us));
  EXPECT_EQ(o.reason, RxReason::below_sensitivity);
  EXPECT_FALSE(o.detected);
}

TEST(Reception, TwoEqualOverlappingFramesAreACollisionForTheFirstAndPreambleMissedForTheSecond) {
  // A -70 dBm [0, 160) locks at 4 us and its SIGNAL field [16, 20) is clean; B -70 dBm
  // [30, 190) arrives while A is locked, past the capture window and not 5 dB stronger:
  // dropped. A's SINR over [30, 160) is -10 log10(1 + 10^(-23.966/10)) = -0.0174 dB: BPSK
  // 1/2 Pe clamps to 1, payload success 0, though alone it would succeed.
  Rx rx(with_capture());
  rx.start(1, 0_us, -70);
  EXPECT_EQ(rx.start(2, 30_us, -70), StartDecision::busy);
  ASSERT_TRUE(rx.phy.locked());
  EXPECT_EQ(*rx.phy.locked(), 1u);
  const auto a = rx.phy.on_signal_end(1, at(160_us));
  EXPECT_EQ(a.reason, RxReason::collision);
  EXPECT_TRUE(a.detected);  // the MAC defers EIFS
  EXPECT_EQ(a.success_probability, 0.0);
  EXPECT_NEAR(a.min_sinr_db, -0.0174, 1e-4);
  const auto b = rx.phy.on_signal_end(2, at(190_us));
  EXPECT_EQ(b.reason, RxReason::preamble_missed);
  EXPECT_FALSE(b.detected);
}

TEST(Reception, TwoEqualFramesInOneDetectionWindowBothMissTheirPreambles) {
  // A at 0 and B at 2 us, both -70 dBm. At 4 us A (the earliest of the strongest) is judged
  // with B as interference: SNR ~0 dB < 4 dB, no lock. At 6 us the same for B.
  Rx rx;
  rx.start(1, 0_us, -70);
  rx.start(2, 2_us, -70);
  EXPECT_FALSE(rx.phy.cca_busy(at(7_us)) && rx.phy.locked());
  EXPECT_FALSE(rx.phy.locked());
  EXPECT_EQ(rx.phy.on_signal_end(1, at(160_us)).reason, RxReason::preamble_missed);
  EXPECT_EQ(rx.phy.on_signal_end(2, at(162_us)).reason, RxReason::preamble_missed);
}

TEST(Reception, AStrongerFrameInTheSameDetectionWindowWins) {
  // A -75 dBm at 0, B -60 dBm at 1 us. At 4 us A is not the strongest: dropped. At 5 us B's
  // SNR is -60 - 10 log10(10^-7.5 + 10^-9.397) dBm ~ 14.9 dB: it locks and is delivered.
  Rx rx;
  rx.start(1, 0_us, -75);
  rx.start(2, 1_us, -60);
  EXPECT_FALSE(rx.phy.cca_busy(at(4_us)) && rx.phy.locked());
  (void)rx.phy.cca_busy(at(5_us));
  ASSERT_TRUE(rx.phy.locked());
  EXPECT_EQ(*rx.phy.locked(), 2u);
  EXPECT_EQ(rx.phy.on_signal_end(1, at(160_us)).reason, RxReason::preamble_missed);
  EXPECT_EQ(rx.phy.on_signal_end(2, at(161_us)).reason, RxReason::delivered);
}

TEST(Reception, AStrongLateFrameIsCapturedWithinTheCaptureWindow) {
  // A -75 dBm [0, 160) locks at 4 us. B -60 dBm at 10 us: 10 <= 4 + 16 and 10 <= 0 + 16,
  // and -60 > -75 + 5: B captures. B locks at 14 us and is delivered, its SINR over A and
  // the floor 15 - 10 log10(1 + 10^(-18.966/10)) = 14.945 dB; A would
  // have succeeded alone: collision, not detected (ns-3 aborts it, no RxEndError).
  Rx rx(with_capture());
  rx.start(1, 0_us, -75);
  EXPECT_EQ(rx.start(2, 10_us, -60), StartDecision::captured);
  (void)rx.phy.cca_busy(at(14_us));
  ASSERT_TRUE(rx.phy.locked());
  EXPECT_EQ(*rx.phy.locked(), 2u);
  const auto a = rx.phy.on_signal_end(1, at(160_us));
  EXPECT_EQ(a.reason, RxReason::collision);
  EXPECT_FALSE(a.detected);
  const auto b = rx.phy.on_signal_end(2, at(170_us));
  EXPECT_EQ(b.reason, RxReason::delivered);
  EXPECT_NEAR(b.min_sinr_db, 14.9452, 1e-4);
}

TEST(Reception, CaptureNeedsTheMarginAndTheWindow) {
  {
    // 4 dB stronger only: -71 > -75 + 5 fails.
    Rx rx(with_capture());
    rx.start(1, 0_us, -75);
    EXPECT_EQ(rx.start(2, 10_us, -71), StartDecision::busy);
  }
  {
    // 30 us after A started: outside the 16 us window.
    Rx rx(with_capture());
    rx.start(1, 0_us, -75);
    EXPECT_EQ(rx.start(2, 30_us, -50), StartDecision::busy);
    EXPECT_EQ(rx.phy.on_signal_end(1, at(160_us)).reason, RxReason::collision);
    EXPECT_EQ(rx.phy.on_signal_end(2, at(190_us)).reason, RxReason::preamble_missed);
  }
  {
    // Capture disabled (ns-3's default): no switch however strong.
    Rx rx;
    rx.start(1, 0_us, -75);
    EXPECT_EQ(rx.start(2, 10_us, -40), StartDecision::busy);
  }
}

TEST(Reception, ATransmittingNodeReceivesNothingAndLosesTheFrameItWasReceiving) {
  Rx rx;
  rx.phy.on_tx_start(at(0_us), at(100_us));
  EXPECT_EQ(rx.start(1, 10_us, -50), StartDecision::transmitting);
  EXPECT_EQ(rx.phy.on_signal_end(1, at(170_us)).reason, RxReason::half_duplex);
  // Locked onto B, then the node transmits at 250 us: B is lost.
  rx.start(2, 200_us, -60);
  (void)rx.phy.cca_busy(at(210_us));
  ASSERT_TRUE(rx.phy.locked());
  rx.phy.on_tx_start(at(250_us), at(300_us));
  EXPECT_FALSE(rx.phy.locked());
  const auto b = rx.phy.on_signal_end(2, at(360_us));
  EXPECT_EQ(b.reason, RxReason::half_duplex);
  EXPECT_FALSE(b.detected);
}

TEST(Reception, ThresholdRuleDeliversIffTheMinimumSinrReachesIt) {
  // Threshold 10 dB. A -80 dBm alone: SNR 13.97 dB -> delivered. A -80 with B -86 dBm
  // overlapping (busy, not captured): SINR = 6 - 10 log10(1 + 10^(-7.966/10)) = 5.356 dB
  // -> collision (alone 13.97 dB >= 10).
  PhyConfig c;
  c.rule = DecisionRule::sinr_threshold;
  c.sinr_threshold_db = 10.0;
  {
    Rx rx(c);
    rx.start(1, 0_us, -80);
    const auto o = rx.phy.on_signal_end(1, at(160_us));
    EXPECT_EQ(o.reason, RxReason::delivered);
    EXPECT_EQ(o.success_probability, 1.0);
  }
  {
    Rx rx(c);
    rx.start(1, 0_us, -80);
    rx.start(2, 50_us, -86);
    const auto o = rx.phy.on_signal_end(1, at(160_us));
    EXPECT_EQ(o.reason, RxReason::collision);
    EXPECT_NEAR(o.min_sinr_db, 5.3564, 1e-4);
    EXPECT_EQ(rx.phy.on_signal_end(2, at(210_us)).reason, RxReason::below_sensitivity);  // -86 < -82
  }
}

TEST(Reception, ErrorModelSuccessIsTheCallersUniformAgainstTheProbability) {
  // -81 dBm (SNR 12.97 dB, above the -82 dBm preamble minimum) at 54 Mb/s: 64-QAM 3/4
  // needs ~20 dB, so p ~ 0 and it fails alone too: below_sensitivity; its header (BPSK
  // 1/2 at 13 dB) passed, so it was received in error: detected (the MAC defers EIFS).
  Rx rx;
  const auto m54 = *rx.s.mode_for_rate(54'000'000);
  const Duration t54 = airtime(m54, rx.s.timing, 100);  // 36 us
  rx.phy.on_signal_start(1, at(0_us), at(t54), -81, m54, 100, 0.0);
  const auto o = rx.phy.on_signal_end(1, at(t54));
  EXPECT_LT(o.success_probability, 1e-6);
  EXPECT_EQ(o.reason, RxReason::below_sensitivity);
  EXPECT_TRUE(o.detected);
  // 24 Mb/s (16-QAM 1/2) at the same SNR has a middling p: u = 0 delivers, u just above p
  // fails (and fails alone with that u: below_sensitivity, detected).
  Rx rx2;
  const auto m24 = *rx2.s.mode_for_rate(24'000'000);
  rx2.phy.on_signal_start(1, at(0_us), at(56_us), -81, m24, 100, 0.0);
  const auto d = rx2.phy.on_signal_end(1, at(56_us));
  ASSERT_GT(d.success_probability, 0.01);
  ASSERT_LT(d.success_probability, 0.99);
  EXPECT_EQ(d.reason, RxReason::delivered);
  rx2.phy.on_signal_start(2, at(100_us), at(156_us), -81, m24, 100, std::nextafter(d.success_probability, 1.0));
  const auto f = rx2.phy.on_signal_end(2, at(156_us));
  EXPECT_EQ(f.success_probability, d.success_probability);
  EXPECT_EQ(f.reason, RxReason::below_sensitivity);
  EXPECT_TRUE(f.detected);
}

TEST(Reception, AHeaderHitByInterferenceReleasesTheLockAtTheEndOfTheSignalField) {
  // A -70 dBm [0, 160) locks at 4 us. B -70 dBm at 17 us lands in A's SIGNAL field
  // [16, 20): over [17, 20) its SINR is -0.017 dB, 18 BPSK 1/2 bits with Pe clamped to 1,
  // so P_header = 0 and the lock is released at 20 us (ns-3 L_SIG_FAILURE): A is a
  // collision, not detected (no EIFS). B arrived while A was locked: preamble_missed.
  // C -60 dBm at 30 us finds the receiver free: its SINR over A + B is
  // 10 log10(1e-6 mW / (2e-7 + 4.01e-10) mW) = 6.981 dB >= 4 dB, it locks and, BPSK 1/2
  // at ~7 dB, is delivered.
  Rx rx;
  rx.start(1, 0_us, -70);
  EXPECT_EQ(rx.start(2, 17_us, -70), StartDecision::busy);
  EXPECT_TRUE(rx.phy.locked());
  EXPECT_FALSE(rx.phy.cca_busy(at(20_us)) && rx.phy.locked());
  EXPECT_FALSE(rx.phy.locked());
  EXPECT_EQ(rx.start(3, 30_us, -60), StartDecision::detecting);
  (void)rx.phy.cca_busy(at(34_us));
  ASSERT_TRUE(rx.phy.locked());
  EXPECT_EQ(*rx.phy.locked(), 3u);
  const auto a = rx.phy.on_signal_end(1, at(160_us));
  EXPECT_EQ(a.reason, RxReason::collision);
  EXPECT_FALSE(a.detected);
  EXPECT_EQ(rx.phy.on_signal_end(2, at(177_us)).reason, RxReason::preamble_missed);
  const auto c = rx.phy.on_signal_end(3, at(190_us));
  EXPECT_EQ(c.reason, RxReason::delivered);
  EXPECT_NEAR(c.min_sinr_db, 6.981, 1e-3);
}

TEST(Reception, SensitivityIsNormalisedToTheChannelWidth) {
  // 802.11p (10 MHz): -101 dBm + 10 log10(10/20) = -104.01 dBm, as ns-3. A -103 dBm frame
  // is processed (it still misses the -82 dBm preamble minimum), a -105 dBm one is not.
  PhyReceiver phy({}, standard_80211p(), std::make_shared<NistErrorRateModel>());
  const auto m = standard_80211p().header_mode();
  EXPECT_EQ(phy.on_signal_start(1, at(0_us), at(200_us), -103, m, 100, 0.5), StartDecision::detecting);
  EXPECT_EQ(phy.on_signal_start(2, at(10_us), at(210_us), -105, m, 100, 0.5), StartDecision::below_sensitivity);
}

TEST(Reception, CcaIsBusyWhileLockedOrAboveTheEnergyThresholdAndSaysUntilWhen) {
  // A -70 dBm [0, 200) locked (its SIGNAL field clean); B -61 dBm [30, 300) arrives while
  // locked (capture off): busy until 300 us: the lock holds to 200, then B is on the air.
  Rx rx;
  rx.start(1, 0_us, -70, 200_us);
  rx.start(2, 30_us, -61, 270_us);
  EXPECT_TRUE(rx.phy.cca_busy(at(50_us)));
  EXPECT_EQ(rx.phy.busy_until(at(50_us)), at(300_us));
  rx.phy.on_signal_end(1, at(200_us));
  EXPECT_TRUE(rx.phy.cca_busy(at(250_us)));
  EXPECT_EQ(rx.phy.busy_until(at(250_us)), at(300_us));
  rx.phy.on_signal_end(2, at(300_us));
  EXPECT_FALSE(rx.phy.cca_busy(at(300_us)));
  EXPECT_EQ(rx.phy.busy_until(at(300_us)), at(300_us));
}

TEST(Reception, CcaHoldsARecognisedFrameBelowTheEnergyThresholdButNotAWeakerOne) {
  // B -65 dBm (< -62 dBm ED, >= -82 dBm CCA sensitivity) is a recognised frame: busy until
  // its end at 300 us. B' -85 dBm (< -82) is not: idle once A ends at 200 us, the total
  // energy -85 dBm being far below -62 dBm.
  {
    Rx rx;
    rx.start(1, 0_us, -70, 200_us);
    rx.start(2, 30_us, -65, 270_us);
    EXPECT_EQ(rx.phy.busy_until(at(50_us)), at(300_us));
    rx.phy.on_signal_end(1, at(200_us));
    EXPECT_TRUE(rx.phy.cca_busy(at(250_us)));
  }
  {
    Rx rx;
    rx.start(1, 0_us, -70, 200_us);
    rx.start(2, 30_us, -85, 270_us);
    EXPECT_EQ(rx.phy.busy_until(at(50_us)), at(200_us));
    rx.phy.on_signal_end(1, at(200_us));
    EXPECT_FALSE(rx.phy.cca_busy(at(250_us)));
    EXPECT_EQ(rx.phy.busy_until(at(250_us)), at(250_us));
  }
}

TEST(Reception, CcaIsBusyOnEnergyAloneAboveTheEdThreshold) {
  // Energy alone holds CCA only for signals the PHY does not process: with
  // rx_sensitivity_dbm = -50, two -64 dBm frames are both "too weak to process", yet
  // together they are -64 + 3.01 = -60.99 dBm >= -62: busy while both are on the air.
  PhyConfig c;
  c.rx_sensitivity_dbm = -50;
  Rx rx(c);
  EXPECT_EQ(rx.start(1, 0_us, -64, 100_us), StartDecision::below_sensitivity);
  EXPECT_FALSE(rx.phy.cca_busy(at(10_us)));
  rx.start(2, 20_us, -64, 100_us);
  EXPECT_TRUE(rx.phy.cca_busy(at(50_us)));
  EXPECT_EQ(rx.phy.busy_until(at(50_us)), at(100_us));
}

TEST(Reception, CcaIsBusyWhileTransmitting) {
  Rx rx;
  rx.phy.on_tx_start(at(10_us), at(110_us));
  EXPECT_TRUE(rx.phy.cca_busy(at(20_us)));
  EXPECT_EQ(rx.phy.busy_until(at(20_us)), at(110_us));
  EXPECT_FALSE(rx.phy.cca_busy(at(110_us)));
}

TEST(Reception, KeepsOnlyTheSignalsThatCanStillMatter) {
  // 1000 frames of 160 us, a new one every 100 us, so two overlap at a time: after each
  // end, only the signals overlapping a pending frame remain (at most 2).
  Rx rx;
  for (int k = 0; k < 1000; ++k) {
    const auto t0 = Duration::nanoseconds(100'000LL * k);
    rx.start(static_cast<SignalId>(k), t0, -70);
    if (k > 0) rx.phy.on_signal_end(static_cast<SignalId>(k - 1), at(t0 + 60_us));
    EXPECT_LE(rx.phy.signals_tracked(), 2u);
    EXPECT_LE(rx.phy.frames_pending(), 2u);
  }
}

TEST(Reception, RefusesAnImpossibleConfigurationNamingTheField) {
  PhyConfig c;
  c.cca_ed_threshold_dbm = NAN;
  EXPECT_NE(invalid_argument_of([&] { PhyReceiver(c, standard_80211a(), std::make_shared<NistErrorRateModel>()); })
                .find("cca_ed_threshold_dbm"),
            std::string::npos);
  EXPECT_THROW(PhyReceiver({}, standard_80211a(), nullptr), std::invalid_argument);
  EXPECT_EQ(to_string(RxReason::preamble_missed), "preamble_missed");
  EXPECT_EQ(to_string(StartDecision::captured), "captured");
}

TEST(Reception, RefusesTimeGoingBackwardsAndUnknownIds) {
  Rx rx;
  rx.start(1, 50_us, -70);
  EXPECT_THROW(rx.start(2, 10_us, -70), std::invalid_argument);
  EXPECT_THROW(rx.phy.on_signal_end(9, at(210_us)), std::invalid_argument);
  EXPECT_THROW(rx.start(3, 60_us, -70, 160_us, 1.0), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------
// Energy only (on_energy_start / on_energy_end): the same channel as on_signal_start for
// every other frame, bit for bit.

namespace {
struct EnergyOnlyCase {
  PhyConfig config;
  const char* name;
  int signals = 2500;  // over 40 ms
  double lo_dbm = -112, hi_dbm = -57;  // their powers, uniform in dBm
};

// Two receivers driven by the same random sequence of signals, transmissions and CCA
// queries. `full` gets every signal through on_signal_start; `lean` gets those below
// energy_only_below_dbm() through on_energy_start. Every outcome of the other frames, and
// every cca_busy and busy_until answer, must be equal (outcomes field by field; min SINR
// bitwise, NaN included). Returns how many weak signals went the energy-only way.
int compare_energy_only(const PhyConfig& config, std::uint64_t seed, int signals = 2500, double lo_dbm = -112,
                        double hi_dbm = -57) {
  const OfdmStandard& st = standard_80211p();
  const OfdmMode mode = *st.mode_for_rate(6'000'000);
  auto model = std::make_shared<NistErrorRateModel>();
  PhyReceiver full(config, st, model), lean(config, st, model);
  const double weak_below = full.energy_only_below_dbm();
  RngStream rng(seed, stream_key("energy_only_test", 0), 0);
  // Events: 0 signal end, 1 tx start, 2 query, 3 signal start (ends first at a tie, as a
  // medium orders them; any fixed order would do, both receivers get the same).
  struct Sig {
    Time start, end;
    double dbm, u;
    bool weak;
  };
  struct Event {
    Time t;
    int kind;
    std::size_t i;
  };
  std::vector<Sig> sigs;
  std::vector<Event> events;
  std::vector<std::pair<Time, Time>> txs;
  const std::int64_t span_ns = 40'000'000;  // 40 ms
  // Slot-aligned starts (13 us), so that starts, ends and detection windows coincide often.
  auto slot_time = [&](std::int64_t slots) { return Time{} + Duration::nanoseconds(13'000 * slots); };
  const Duration lens[] = {Duration::nanoseconds(4'000 + 60'000), Duration::nanoseconds(104'000),
                           Duration::nanoseconds(160'000), Duration::nanoseconds(416'000)};
  for (int k = 0; k < signals; ++k) {
    const Time s = slot_time(static_cast<std::int64_t>(rng.uniform01() * (span_ns / 13'000)));
    const Duration len = lens[static_cast<std::size_t>(rng.uniform01() * 4)];
    const double dbm = lo_dbm + (hi_dbm - lo_dbm) * rng.uniform01();
    sigs.push_back({s, s + len, dbm, rng.uniform01(), dbm < weak_below});
    events.push_back({s, 3, sigs.size() - 1});
    events.push_back({s + len, 0, sigs.size() - 1});
  }
  for (int k = 0; k < 60; ++k) {
    const Time s = slot_time(static_cast<std::int64_t>(rng.uniform01() * (span_ns / 13'000)));
    txs.emplace_back(s, s + lens[static_cast<std::size_t>(rng.uniform01() * 4)]);
    events.push_back({s, 1, txs.size() - 1});
  }
  for (int k = 0; k < 6000; ++k) {
    // Queries on the slot grid, on the 4 us detection-window grid, and anywhere.
    const double r = rng.uniform01();
    const auto ns = static_cast<std::int64_t>(rng.uniform01() * static_cast<double>(span_ns));
    const Time q = r < 0.4 ? slot_time(ns / 13'000) : r < 0.7 ? slot_time(ns / 13'000) + Duration::nanoseconds(4'000)
                                                            : Time{} + Duration::nanoseconds(ns);
    events.push_back({q, 2, 0});
  }
  std::sort(events.begin(), events.end(), [](const Event& a, const Event& b) {
    return a.t != b.t ? a.t < b.t : a.kind != b.kind ? a.kind < b.kind : a.i < b.i;
  });
  int weak = 0;
  for (const Event& e : events) {
    switch (e.kind) {
      case 3: {
        const Sig& s = sigs[e.i];
        const StartDecision d = full.on_signal_start(e.i, s.start, s.end, s.dbm, mode, 200, s.u);
        if (s.weak) {
          lean.on_energy_start(e.i, s.start, s.end, s.dbm);
          EXPECT_TRUE(d == StartDecision::below_sensitivity || d == StartDecision::detecting ||
                      d == StartDecision::busy || d == StartDecision::transmitting);
          ++weak;
        } else {
          EXPECT_EQ(lean.on_signal_start(e.i, s.start, s.end, s.dbm, mode, 200, s.u), d);
        }
        break;
      }
      case 0: {
        const Sig& s = sigs[e.i];
        const RxOutcome a = full.on_signal_end(e.i, s.end);
        if (s.weak) {
          lean.on_energy_end(e.i, s.end);
          EXPECT_TRUE(a.reason == RxReason::below_sensitivity || a.reason == RxReason::half_duplex);
          EXPECT_FALSE(a.detected);
        } else {
          const RxOutcome b = lean.on_signal_end(e.i, s.end);
          EXPECT_EQ(a.reason, b.reason) << "signal " << e.i;
          EXPECT_EQ(a.detected, b.detected);
          EXPECT_EQ(a.success_probability, b.success_probability);
          EXPECT_TRUE(a.min_sinr_db == b.min_sinr_db || (std::isnan(a.min_sinr_db) && std::isnan(b.min_sinr_db)));
        }
        break;
      }
      case 1:
        full.on_tx_start(txs[e.i].first, txs[e.i].second);
        lean.on_tx_start(txs[e.i].first, txs[e.i].second);
        break;
      case 2: {
        const bool busy = full.cca_busy(e.t);
        EXPECT_EQ(lean.cca_busy(e.t), busy) << "at " << e.t.ns() << " ns";
        if (busy) EXPECT_EQ(lean.busy_until(e.t), full.busy_until(e.t)) << "at " << e.t.ns() << " ns";
        EXPECT_EQ(lean.locked(), full.locked());
        break;
      }
    }
  }
  EXPECT_LE(lean.frames_pending(), full.frames_pending());
  return weak;
}
}  // namespace

TEST(EnergyOnly, EveryOtherOutcomeAndEveryCcaAnswerIsTheSameAsThroughTheFullPath) {
  std::vector<EnergyOnlyCase> cases;
  cases.push_back({PhyConfig{}, "defaults"});
  PhyConfig low_ed;  // energy detection at -90 dBm: sums of weak signals reach it
  low_ed.cca_ed_threshold_dbm = -90;
  cases.push_back({low_ed, "energy detection at -90 dBm"});
  PhyConfig at_start = low_ed;
  at_start.cca_after_detection = false;
  cases.push_back({at_start, "CCA from the first instant"});
  PhyConfig capture = low_ed;
  capture.capture_enabled = true;
  cases.push_back({capture, "capture"});
  PhyConfig threshold;
  threshold.rule = DecisionRule::sinr_threshold;
  threshold.cca_ed_threshold_dbm = -95;
  cases.push_back({threshold, "SINR threshold rule"});
  // So many weak signals (about 14 at a time) that their sum alone crosses energy detection
  // at -86 dBm about half the time, often while some of them are still in their detection
  // window.
  PhyConfig dense;
  dense.cca_ed_threshold_dbm = -86;
  cases.push_back({dense, "dense weak traffic, energy detection at -86 dBm", 3000, -106, -84});
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    for (std::uint64_t seed = 1; seed <= 3; ++seed) EXPECT_GT(compare_energy_only(c.config, seed, c.signals, c.lo_dbm, c.hi_dbm), 500);
    if (HasFailure()) return;
  }
}

TEST(EnergyOnly, ThresholdIsTheLowestOfPreambleCcaAndEnergyDetectionAndASignalAboveItIsRefused) {
  Rx rx;
  EXPECT_EQ(rx.phy.energy_only_below_dbm(), -82.0);
  EXPECT_THROW(rx.phy.on_energy_start(1, at(0_us), at(100_us), -82.0), std::invalid_argument);
  rx.phy.on_energy_start(1, at(0_us), at(100_us), -82.5);
  EXPECT_EQ(rx.phy.signals_tracked(), 1u);
  EXPECT_EQ(rx.phy.frames_pending(), 0u);
  rx.phy.on_energy_end(1, at(100_us));
  EXPECT_EQ(rx.phy.signals_tracked(), 0u);
  PhyConfig c;
  c.cca_ed_threshold_dbm = -90;
  EXPECT_EQ(Rx(c).phy.energy_only_below_dbm(), -90.0);
  c.capture_enabled = true;
  c.capture_margin_db = -1;  // a weaker frame could capture: nothing is energy only
  EXPECT_EQ(Rx(c).phy.energy_only_below_dbm(), -INFINITY);
}

// The two shortcuts of Interference: total_w() bounds energy_w at every time, and
// energy_below_at (which now looks at ends only) equals a scan of every start and end.
TEST(Interference, TotalBoundsTheEnergyAndEnergyBelowAtEqualsAScanOfEveryChange) {
  RngStream rng(7, stream_key("interference_test", 0), 0);
  for (int round = 0; round < 200; ++round) {
    Interference in(1e-13);
    std::vector<Time> changes;
    for (int k = 0; k < 30; ++k) {
      const Time s = Time{} + Duration::nanoseconds(1'000 * static_cast<std::int64_t>(rng.uniform01() * 500));
      const Time e = s + Duration::nanoseconds(1'000 * (1 + static_cast<std::int64_t>(rng.uniform01() * 200)));
      in.add(static_cast<SignalId>(k), s, e, dbm_to_w(-100 + 40 * rng.uniform01()));
      changes.push_back(s);
      changes.push_back(e);
    }
    std::sort(changes.begin(), changes.end());
    const double threshold = dbm_to_w(-75 + 15 * rng.uniform01());
    for (int q = 0; q < 20; ++q) {
      const Time t = Time{} + Duration::nanoseconds(static_cast<std::int64_t>(rng.uniform01() * 700'000));
      ASSERT_LE(in.energy_w(t), in.total_w());
      Time expected = Time::max();
      if (in.energy_w(t) < threshold) expected = t;
      else
        for (Time c : changes)
          if (c > t && in.energy_w(c) < threshold) {
            expected = c;
            break;
          }
      ASSERT_EQ(in.energy_below_at(threshold, t), expected);
    }
  }
}

// frame_success from one pass over the whole frame equals the product of the two windows'
// own passes (sinr_chunks of the SIGNAL field and of the payload), bit for bit.
TEST(Interference, FrameSuccessFromTheWholeFramesChunksEqualsThePerWindowPasses) {
  const OfdmStandard& s = standard_80211a();
  const OfdmMode m = *s.mode_for_rate(12'000'000);
  const NistErrorRateModel nist;
  RngStream rng(9, stream_key("interference_test", 1), 0);
  for (int round = 0; round < 300; ++round) {
    Interference in(thermal_noise_w(20e6, 7));
    const Time f0 = Time{} + Duration::nanoseconds(100'000);
    const Time f1 = f0 + Duration::nanoseconds(20'000 + 1'000 * static_cast<std::int64_t>(rng.uniform01() * 300));
    in.add(0, f0, f1, dbm_to_w(-70));
    for (int k = 1; k < 12; ++k) {
      const Time a = Time{} + Duration::nanoseconds(1'000 * static_cast<std::int64_t>(rng.uniform01() * 400));
      in.add(static_cast<SignalId>(k), a, a + Duration::nanoseconds(1'000 * (1 + static_cast<std::int64_t>(rng.uniform01() * 60))),
             dbm_to_w(-95 + 25 * rng.uniform01()));
    }
    const Time hs = f0 + s.timing.preamble, ps = hs + s.timing.signal;
    const double header = chunks_success(in.sinr_chunks(0, hs, ps), s.header_mode(), nist);
    const double payload = chunks_success(in.sinr_chunks(0, ps, f1), m, nist);
    const FrameSuccess r = frame_success(in, 0, m, s, nist);
    ASSERT_EQ(r.header, header);
    ASSERT_EQ(r.payload, payload);
  }
}
