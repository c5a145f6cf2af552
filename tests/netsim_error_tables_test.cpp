// Tests of ns-3's default error rate model (TableErrorRateModel, table_error_rate.hpp) and
// its fallback (YansErrorRateModel). Expected values are worked by hand from ns-3's
// formulas and the table entries quoted next to each; the one measured figure is the ns-3
// 3.37 run's: a 100-byte chunk at 6 Mb/s and 0 dB has PER 0.1036 (Yans: 0.0436).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <stdexcept>

#include "dmpc/netsim/phy/error_rate.hpp"
#include "dmpc/netsim/phy/interference.hpp"
#include "dmpc/netsim/phy/ofdm.hpp"
#include "dmpc/netsim/phy/table_error_rate.hpp"
#include "dmpc/netsim/phy/units.hpp"

using namespace dmpc;
using namespace dmpc::netsim::phy;

namespace {
const OfdmMode& mode_a(std::uint64_t mbps) {
  for (const auto& m : standard_80211a().modes)
    if (m.data_rate_bps == mbps * 1'000'000) return m;
  throw std::logic_error("no such 802.11a rate");
}
constexpr std::uint64_t bytes(std::uint64_t n) { return 8 * n; }
double per(const ErrorRateModel& model, const OfdmMode& m, double db, std::uint64_t bits) {
  return 1.0 - model.chunk_success_rate(m, db_to_ratio(db), bits);
}
}  // namespace

// ---------------------------------------------------------------------------------------
// The tables

TEST(ErrorTables, RowsAreNs3sMcs0To6InHalfDbStepsFromPerOneToPerZero) {
  // Row lengths of ns-3's AwgnErrorTableBcc32 / AwgnErrorTableBcc1458, MCS 0..6.
  const std::size_t len32[] = {13, 13, 13, 16, 14, 17, 16};
  const std::size_t len1458[] = {10, 9, 10, 11, 10, 13, 12};
  const double first32[] = {-3.5, -0.5, 2.0, 4.0, 8.0, 11.5, 13.0};
  const double first1458[] = {-1.0, 2.0, 4.5, 7.5, 11.0, 14.5, 16.0};
  for (unsigned mcs = 0; mcs < kBccTableMcsCount; ++mcs) {
    for (const auto which : {BccTable::small32, BccTable::large1458}) {
      const auto t = awgn_bcc_table(which, mcs);
      const bool small = which == BccTable::small32;
      ASSERT_EQ(t.size(), small ? len32[mcs] : len1458[mcs]) << mcs;
      EXPECT_EQ(t.front().snr_db, small ? first32[mcs] : first1458[mcs]) << mcs;
      EXPECT_EQ(t.front().per, 1.0);
      EXPECT_EQ(t.back().per, 0.0);
      for (std::size_t i = 1; i < t.size(); ++i) {
        EXPECT_EQ(t[i].snr_db - t[i - 1].snr_db, 0.5) << mcs << " " << i;
        EXPECT_LE(t[i].per, t[i - 1].per) << mcs << " " << i;
      }
    }
  }
  // Spot entries: Bcc32 MCS0 at 0 dB 0.0344; Bcc1458 MCS0 at 0 dB 0.8185; Bcc1458 MCS6 at
  // 18 dB 0.2091.
  EXPECT_EQ(awgn_bcc_table(BccTable::small32, 0)[7].per, 0.0344);
  EXPECT_EQ(awgn_bcc_table(BccTable::large1458, 0)[2].per, 0.8185);
  EXPECT_EQ(awgn_bcc_table(BccTable::large1458, 6)[4].per, 0.2091);
  EXPECT_THROW(awgn_bcc_table(BccTable::small32, 7), std::out_of_range);
}

TEST(ErrorTables, NonHtModesMapOntoHtMcs0To6AndBpsk34HasNone) {
  for (const auto* s : {&standard_80211a(), &standard_80211p()}) {
    const auto& m = s->modes;
    EXPECT_EQ(table_mcs_for(m[0]), 0u) << s->name;  // BPSK 1/2
    EXPECT_EQ(table_mcs_for(m[1]), std::nullopt);   // BPSK 3/4
    EXPECT_EQ(table_mcs_for(m[2]), 1u);             // QPSK 1/2
    EXPECT_EQ(table_mcs_for(m[3]), 2u);             // QPSK 3/4
    EXPECT_EQ(table_mcs_for(m[4]), 3u);             // 16-QAM 1/2
    EXPECT_EQ(table_mcs_for(m[5]), 4u);             // 16-QAM 3/4
    EXPECT_EQ(table_mcs_for(m[6]), 5u);             // 64-QAM 2/3
    EXPECT_EQ(table_mcs_for(m[7]), 6u);             // 64-QAM 3/4
  }
}

// ---------------------------------------------------------------------------------------
// Lookup: rounding, the table's range, interpolation

TEST(TableErrorRate, SnrIsRoundedToHundredthsOfADbHalfUp) {
  EXPECT_DOUBLE_EQ(TableErrorRateModel::rounded_snr_db(db_to_ratio(1.234)), 1.23);
  EXPECT_DOUBLE_EQ(TableErrorRateModel::rounded_snr_db(db_to_ratio(1.236)), 1.24);
  EXPECT_DOUBLE_EQ(TableErrorRateModel::rounded_snr_db(db_to_ratio(-0.004)), 0.0);
  EXPECT_DOUBLE_EQ(TableErrorRateModel::rounded_snr_db(db_to_ratio(-0.006)), -0.01);
  EXPECT_EQ(TableErrorRateModel::rounded_snr_db(1.0), 0.0);
  EXPECT_EQ(TableErrorRateModel::rounded_snr_db(0.0), -INFINITY);
}

TEST(TableErrorRate, TablePerIsExactOnAnEntryOneBelowZeroAboveAndLinearBetween) {
  const auto t = awgn_bcc_table(BccTable::small32, 0);  // MCS0, 32 bytes
  EXPECT_EQ(TableErrorRateModel::table_per(t, 0.0), 0.0344);
  EXPECT_EQ(TableErrorRateModel::table_per(t, -3.5), 1.0);   // first entry
  EXPECT_EQ(TableErrorRateModel::table_per(t, -3.51), 1.0);  // below
  EXPECT_EQ(TableErrorRateModel::table_per(t, 2.5), 0.0);    // last entry
  EXPECT_EQ(TableErrorRateModel::table_per(t, 40.0), 0.0);   // above
  // 0.25 dB: halfway between 0 dB (0.0344) and 0.5 dB (0.0085): 0.02145.
  EXPECT_NEAR(TableErrorRateModel::table_per(t, 0.25), 0.02145, 1e-15);
  // 0.1 dB: 0.0344 + 0.2 * (0.0085 - 0.0344) = 0.02922.
  EXPECT_NEAR(TableErrorRateModel::table_per(t, 0.1), 0.02922, 1e-14);
}

// ---------------------------------------------------------------------------------------
// The model

TEST(TableErrorRate, PerAt0dbFor100BytesAt6MbpsIsNs3s) {
  // Bcc32 MCS0 at 0 dB: 0.0344; 100 bytes: 1 - (1 - 0.0344)^(100/32) = 0.1036215.
  // The ns-3 3.37 run printed 0.1036; Yans gives 0.0436 for the same chunk.
  TableErrorRateModel table;
  YansErrorRateModel yans;
  EXPECT_NEAR(per(table, mode_a(6), 0.0, bytes(100)), 0.1036, 0.0005);
  EXPECT_NEAR(per(table, mode_a(6), 0.0, bytes(100)), 0.10362150589, 1e-10);
  EXPECT_NEAR(per(yans, mode_a(6), 0.0, bytes(100)), 0.0436, 0.0005);
}

TEST(TableErrorRate, EqualsTheHandComputedValues) {
  // size = bits / 8 bytes; table by size (< 400: 32 bytes, else 1458); PER rescaled by
  // 1 - (1 - PER)^(size / table size):
  //   6 Mb/s, 32 B, 0 dB: Bcc32 MCS0 0.0344, no rescaling -> 0.0344
  //   6 Mb/s, 100 B, 0.25 dB: (0.0344 + 0.0085) / 2 = 0.02145 -> 0.0655158460
  //   6 Mb/s, 1000 B, 1.234 dB -> 1.23 dB: Bcc1458 MCS0 1.0 dB 0.0663, 1.5 dB 0.0112:
  //            0.0663 + 0.46 (0.0112 - 0.0663) = 0.040954 -> 0.0282731648
  //   24 Mb/s (MCS3), 1000 B, 9.2 dB: Bcc1458 9.0 dB 0.4341, 9.5 dB 0.1419:
  //            0.4341 + 0.4 (0.1419 - 0.4341) = 0.31722 -> 0.2302707482
  //   36 Mb/s (MCS4), 100 B, 11 dB: Bcc32 0.1572 -> 0.4140114277
  //   54 Mb/s (MCS6), 200 B, 16 dB: Bcc32 0.2520 -> 0.8371135393
  //   6 Mb/s, 1458 B, 0 dB: Bcc1458 0.8185, no rescaling -> 0.8185
  TableErrorRateModel table;
  EXPECT_NEAR(per(table, mode_a(6), 0.0, bytes(32)), 0.0344, 1e-12);
  EXPECT_NEAR(per(table, mode_a(6), 0.25, bytes(100)), 0.0655158460, 1e-9);
  EXPECT_NEAR(per(table, mode_a(6), 1.234, bytes(1000)), 0.0282731648, 1e-9);
  EXPECT_NEAR(per(table, mode_a(24), 9.2, bytes(1000)), 0.2302707482, 1e-9);
  EXPECT_NEAR(per(table, mode_a(36), 11.0, bytes(100)), 0.4140114277, 1e-9);
  EXPECT_NEAR(per(table, mode_a(54), 16.0, bytes(200)), 0.8371135393, 1e-9);
  EXPECT_NEAR(per(table, mode_a(6), 0.0, bytes(1458)), 0.8185, 1e-12);
}

TEST(TableErrorRate, OutsideTheTableThePerIsOneBelowAndZeroAbove) {
  TableErrorRateModel table;
  // Bcc32 MCS0 spans -3.5 .. 2.5 dB.
  EXPECT_EQ(per(table, mode_a(6), -3.6, bytes(100)), 1.0);
  EXPECT_EQ(per(table, mode_a(6), 2.6, bytes(100)), 0.0);
  EXPECT_EQ(table.chunk_success_rate(mode_a(6), 0.0, bytes(100)), 0.0);  // -inf dB
  // Bcc32 MCS6 spans 13 .. 20.5 dB.
  EXPECT_EQ(per(table, mode_a(54), 12.9, bytes(100)), 1.0);
  EXPECT_EQ(per(table, mode_a(54), 20.6, bytes(100)), 0.0);
}

TEST(TableErrorRate, APerBelowOneInAHundredThousandAfterRescalingIsZero) {
  TableErrorRateModel table;
  // Bcc1458 MCS0 at 3 dB: 1e-5. 1500 B: 1 - (1 - 1e-5)^(1500/1458) = 1.0288e-5, kept;
  // 1000 B: 6.8587e-6 < 1e-5 -> 0.
  EXPECT_NEAR(per(table, mode_a(6), 3.0, bytes(1500)), 1.02880644e-5, 1e-12);
  EXPECT_EQ(per(table, mode_a(6), 3.0, bytes(1000)), 0.0);
  // Bcc32 MCS0 at 2 dB: 9e-5. 10 B: 1 - (1 - 9e-5)^(10/32) = 2.8126e-5, kept.
  EXPECT_NEAR(per(table, mode_a(6), 2.0, bytes(10)), 2.81258702e-5, 1e-12);
}

TEST(TableErrorRate, TheSizeThresholdPicksTheTableAt400Bytes) {
  TableErrorRateModel table;
  EXPECT_EQ(table.size_threshold_bytes(), 400u);
  // 399 B: Bcc32 0.0344 -> 1 - 0.9656^(399/32) = 0.3536901135;
  // 400 B: Bcc1458 0.8185 -> 1 - 0.1815^(400/1458) = 0.3738563618.
  EXPECT_NEAR(per(table, mode_a(6), 0.0, bytes(399)), 0.3536901135, 1e-9);
  EXPECT_NEAR(per(table, mode_a(6), 0.0, bytes(400)), 0.3738563618, 1e-9);
  // Sizes are whole bytes, truncated: 3199 bits are 399 bytes.
  EXPECT_EQ(per(table, mode_a(6), 0.0, 3199), per(table, mode_a(6), 0.0, bytes(399)));
  // Another threshold: 399 B with threshold 399 uses the 1458-byte table.
  TableErrorRateModel low(399);
  EXPECT_NEAR(per(low, mode_a(6), 0.0, bytes(399)), 1.0 - std::pow(0.1815, 399.0 / 1458.0), 1e-12);
}

TEST(TableErrorRate, ASubByteChunkIsAOneByteFrameButZeroBitsSucceed) {
  TableErrorRateModel table;
  // ns-3: size = max(1, nbits / 8). Bcc32 MCS0 0 dB, 1 B: 1 - 0.9656^(1/32).
  const double one_byte = 1.0 - std::pow(0.9656, 1.0 / 32.0);
  EXPECT_NEAR(1.0 - table.success_rate(mode_a(6), 1.0, 7), one_byte, 1e-15);
  EXPECT_NEAR(1.0 - table.success_rate(mode_a(6), 1.0, 0), one_byte, 1e-15);
  // The interface's contract (error_rate.hpp): zero bits always succeed.
  EXPECT_EQ(table.chunk_success_rate(mode_a(6), 1.0, 0), 1.0);
}

TEST(TableErrorRate, SuccessIsMonotoneInSinrForEveryModeAndSize) {
  TableErrorRateModel table;
  for (const auto* s : {&standard_80211a(), &standard_80211p()}) {
    for (const auto& m : s->modes) {
      for (const std::uint64_t size : {1u, 32u, 100u, 399u, 400u, 1458u, 2304u}) {
        double last = 0;
        for (int centi = -1000; centi <= 3500; ++centi) {
          const double db = centi / 100.0 + 0.003;
          const double p = table.chunk_success_rate(m, db_to_ratio(db), bytes(size));
          ASSERT_GE(p, last) << m.name << " " << size << " B at " << db << " dB";
          ASSERT_LE(p, 1.0);
          last = p;
        }
        EXPECT_EQ(last, 1.0) << m.name << " " << size;
      }
    }
  }
}

TEST(TableErrorRate, BothWidthsUseTheSameTablesAndFallback) {
  TableErrorRateModel table;
  const auto& a = standard_80211a().modes;
  const auto& p = standard_80211p().modes;
  for (std::size_t i = 0; i < a.size(); ++i)
    for (double db : {-1.0, 0.5, 4.0, 9.2, 17.3})
      EXPECT_NEAR(table.chunk_success_rate(a[i], db_to_ratio(db), 4000),
                  table.chunk_success_rate(p[i], db_to_ratio(db), 4000), 1e-12)
          << a[i].name << " " << db;
}

TEST(TableErrorRate, AFrameAloneIsTheSignalFieldAndThePayloadChunk) {
  // 100 B at 6 Mb/s: SIGNAL 4 us = 24 bits = 3 B; payload ceil((16 + 6 + 800) / 24) = 35
  // symbols = 140 us = 840 bits = 105 B. At 0 dB (Bcc32 MCS0 0.0344) the frame succeeds with
  // 0.9656^(3/32) * 0.9656^(105/32) = 0.9656^(108/32): PER 0.1114318491.
  TableErrorRateModel table;
  const auto& s = standard_80211a();
  const auto f = frame_success_alone(1.0, airtime(mode_a(6), s.timing, 100), mode_a(6), s, table);
  EXPECT_NEAR(1.0 - f.header, 1.0 - std::pow(0.9656, 3.0 / 32.0), 1e-12);
  EXPECT_NEAR(1.0 - f.payload, 1.0 - std::pow(0.9656, 105.0 / 32.0), 1e-12);
  EXPECT_NEAR(1.0 - f.total(), 0.1114318491, 1e-9);
}

// ---------------------------------------------------------------------------------------
// Yans (the fallback)

TEST(YansErrorRate, RatesAndSpreadAreNs3s) {
  EXPECT_EQ(YansErrorRateModel::phy_rate_bps(mode_a(6)), 12'000'000u);
  EXPECT_EQ(YansErrorRateModel::phy_rate_bps(mode_a(9)), 12'000'000u);
  EXPECT_EQ(YansErrorRateModel::phy_rate_bps(mode_a(48)), 72'000'000u);
  EXPECT_EQ(YansErrorRateModel::phy_rate_bps(mode_a(54)), 72'000'000u);
  for (const auto& m : standard_80211a().modes) EXPECT_EQ(YansErrorRateModel::signal_spread_hz(m), 20'000'000u);
  for (const auto& m : standard_80211p().modes) EXPECT_EQ(YansErrorRateModel::signal_spread_hz(m), 10'000'000u);
}

TEST(YansErrorRate, At9MbpsTheTableModelFallsBackToYans) {
  // BPSK 3/4: Eb/N0 = s * 20e6 / 12e6; p = 0.5 erfc(sqrt(Eb/N0)); dfree 5, adfree 8;
  // P_5 = sum_{i=3}^{4} C(5,i) p^i (1-p)^(5-i) (ns-3 leaves out i = 5); CSR = (1 - 8 P_5)^bits.
  //   2 dB: p = 0.0107674465, 800 bits: PER 0.0756022482
  //   4 dB: p = 0.0019042295, 800 bits: PER 4.405557e-4
  YansErrorRateModel yans;
  TableErrorRateModel table;
  const OfdmMode& m9 = mode_a(9);
  const double p2 = YansErrorRateModel::bpsk_ber(db_to_ratio(2), 20'000'000, 12'000'000);
  EXPECT_NEAR(p2, 0.0107674465, 1e-10);
  EXPECT_NEAR(YansErrorRateModel::pd(p2, 5), 10 * p2 * p2 * p2 * (1 - p2) * (1 - p2) + 5 * std::pow(p2, 4) * (1 - p2),
              1e-18);
  EXPECT_NEAR(per(yans, m9, 2.0, 800), 0.0756022482, 1e-9);
  EXPECT_NEAR(per(yans, m9, 4.0, 800), 4.405557044e-4, 1e-12);
  for (double db : {-2.0, 0.0, 2.0, 4.0, 6.0})
    for (std::uint64_t bits : {8u, 800u, 3200u, 12000u})
      EXPECT_EQ(table.chunk_success_rate(m9, db_to_ratio(db), bits), yans.chunk_success_rate(m9, db_to_ratio(db), bits));
  // 802.11p's 4.5 Mb/s: W / R = 10e6 / 6e6, the same.
  EXPECT_NEAR(per(table, standard_80211p().modes[1], 4.0, 800), 4.405557044e-4, 1e-12);
}

TEST(YansErrorRate, EqualsTheHandComputedValuesForQam) {
  // QPSK 3/4 (18 Mb/s), 8 dB, 1000 bits: z1 = 0.5 erfc(sqrt(1.5 * 2 * Eb/N0 / 3)),
  //   dfree 5 (a 8), 6 (a 31): CSR 0.9999193376.
  // 64-QAM 2/3 (48 Mb/s), 18 dB, 1000 bits: dfree 6 (a 1), 7 (a 16): CSR 0.9946540639.
  // BPSK 1/2 (6 Mb/s), 0 dB, 800 bits: dfree 10 (a 11): PER 0.0435805388.
  YansErrorRateModel yans;
  EXPECT_NEAR(yans.chunk_success_rate(mode_a(18), db_to_ratio(8), 1000), 0.9999193376, 1e-9);
  EXPECT_NEAR(yans.chunk_success_rate(mode_a(48), db_to_ratio(18), 1000), 0.9946540639, 1e-9);
  EXPECT_NEAR(per(yans, mode_a(6), 0.0, 800), 0.0435805388, 1e-9);
  EXPECT_EQ(yans.chunk_success_rate(mode_a(6), 1.0, 0), 1.0);
  EXPECT_THROW(YansErrorRateModel::pd(0.1, 13), std::invalid_argument);
}

TEST(YansErrorRate, SuccessIsMonotoneInSinrForEveryMode) {
  YansErrorRateModel yans;
  for (const auto& m : standard_80211a().modes) {
    double last = 0;
    for (double db = -5; db <= 35; db += 0.25) {
      const double p = yans.chunk_success_rate(m, db_to_ratio(db), 8000);
      EXPECT_GE(p, last) << m.name << " at " << db << " dB";
      EXPECT_LE(p, 1.0);
      last = p;
    }
    EXPECT_GT(last, 0.999) << m.name;
  }
}

// The shortcut for a SINR past the table's last (PER 0) entry returns exactly what the
// rounding, lookup and length scaling return, for every table, MCS and both frame sizes of
// each table, over a fine grid of SINRs from 1 dB below the last entry to 40 dB above.
TEST(TableErrorRate, TheShortcutPastTheLastEntryEqualsTheFullLookupBitForBit) {
  const TableErrorRateModel model;
  const OfdmStandard& a = standard_80211a();
  int checked = 0, shortcut = 0;
  for (const OfdmMode& mode : a.modes) {
    const auto mcs = table_mcs_for(mode);
    if (!mcs) continue;
    for (const std::uint64_t bytes : {std::uint64_t{20}, kBccSmallFrameBytes, std::uint64_t{399}, std::uint64_t{400},
                                      kBccLargeFrameBytes, std::uint64_t{3000}}) {
      const bool small = bytes < model.size_threshold_bytes();
      const auto table = awgn_bcc_table(small ? BccTable::small32 : BccTable::large1458, *mcs);
      const double table_bytes = static_cast<double>(small ? kBccSmallFrameBytes : kBccLargeFrameBytes);
      for (double db = table.back().snr_db - 1.0; db < table.back().snr_db + 40.0; db += 0.0037) {
        const double sinr = db_to_ratio(db);
        // ns-3's DoGetChunkSuccessRate, written out from the public pieces.
        double per = TableErrorRateModel::table_per(table, TableErrorRateModel::rounded_snr_db(sinr));
        if (static_cast<double>(bytes) != table_bytes)
          per = 1.0 - std::pow(1 - per, static_cast<double>(bytes) / table_bytes);
        if (per < 1e-5) per = 0.0;
        const double expected = 1.0 - per;
        const double got = model.success_rate(mode, sinr, bytes * 8);
        ASSERT_EQ(got, expected) << mode.name << " " << bytes << " B at " << db << " dB";
        ++checked;
        shortcut += db > table.back().snr_db + 0.011;
      }
    }
  }
  EXPECT_GT(checked, 100000);
  EXPECT_GT(shortcut, checked / 2);
}
