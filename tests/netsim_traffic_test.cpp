// Traffic-only runs (netsim/traffic.hpp): the ns-3 peer's workload format as we read it,
// and lone pairs whose outcome follows from our own model alone (the reach step at the
// -82 dBm preamble floor, the airtime of a 100-byte MPDU), not from ns-3's numbers.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "dmpc/netsim/traffic.hpp"

using namespace dmpc;
using namespace dmpc::netsim;

namespace {

// The error message of parsing `text` as "w.txt", or "" if it parses.
std::string error_of(const std::string& text) {
  try {
    parse_workload(text, "w.txt");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(TrafficWorkload, AGoodFileGivesItsNodesWithTimesRoundedToTheNanosecondAsNs3Does) {
  const Workload w = parse_workload(
      "# comment\n\nduration_s 2.5   # trailing comment\nmpdu_bytes 100\n"
      "node 0 1.5 -2 0.001000020 0.010000000\nnode 1 3 4 0 0\n",
      "w.txt");
  EXPECT_EQ(w.duration.ns(), 2'500'000'000);
  EXPECT_EQ(w.mpdu_bytes, 100u);
  ASSERT_EQ(w.nodes.size(), 2u);
  EXPECT_EQ(w.nodes[0].pos.x, 1.5);
  EXPECT_EQ(w.nodes[0].pos.y, -2.0);
  EXPECT_EQ(w.nodes[0].offset.ns(), 1'000'020);
  EXPECT_EQ(w.nodes[0].period.ns(), 10'000'000);
  EXPECT_EQ(w.nodes[1].period.ns(), 0);
}

TEST(TrafficWorkload, ABadLineIsRefusedWithTheFileAndLineNumber) {
  const std::string head = "duration_s 1\nmpdu_bytes 100\n";
  EXPECT_EQ(error_of(head + "node 0 0 0 0 0.01\nnode 2 0 0 0 0.01\n"),
            "w.txt:4: node id 2, expected 1 (ids 0..n-1 in order)");
  EXPECT_EQ(error_of(head + "nodes 0 0 0 0 0.01\n"), "w.txt:3: unknown directive 'nodes' (duration_s, mpdu_bytes, arrivals, node)");
  EXPECT_EQ(error_of(head + "arrivals bursty\nnode 0 0 0 0 0.01\n"), "w.txt:3: arrivals 'bursty': must be periodic or poisson");
  EXPECT_EQ(error_of(head + "node 0 0 0 0 0.01\narrivals poisson\n"), "w.txt:4: arrivals after the first node line (headers come first)");
  EXPECT_EQ(error_of(head + "arrivals poisson\narrivals poisson\n"), "w.txt:4: arrivals given twice");
  EXPECT_EQ(error_of(head + "node 0 0 zero 0 0.01\n"), "w.txt:3: y_m 'zero' is not a number");
  EXPECT_EQ(error_of(head + "node 0 0 0 0\n"), "w.txt:3: missing period_s");
  EXPECT_EQ(error_of(head + "node 0 0 0 0 0.01 7\n"), "w.txt:3: unexpected field '7'");
  EXPECT_EQ(error_of(head + "node 0 0 0 -1 0.01\n"), "w.txt:3: offset_s must be >= 0");
  EXPECT_EQ(error_of("duration_s 1\nnode 0 0 0 0 0.01\n"), "w.txt:2: node line before duration_s and mpdu_bytes");
  EXPECT_EQ(error_of("duration_s 1\nmpdu_bytes 47\n"), "w.txt:2: mpdu_bytes must be between 48 and 2304");
  EXPECT_EQ(error_of("duration_s 1s\n"), "w.txt:1: duration_s '1s' is not a number");
  EXPECT_EQ(error_of(head), "w.txt: needs duration_s, mpdu_bytes and node lines");
  EXPECT_EQ(error_of(head + "node 0 0 0 0 0.01\n"), "");
}

// Node 0 sends every 10 ms from 1 ms for 1 s (100 frames); node 1 listens at distance d.
Workload pair(double d) {
  return parse_workload("duration_s 1\nmpdu_bytes 100\nnode 0 0 0 0.001 0.010\nnode 1 " + std::to_string(d) + " 0 0 0\n", "pair");
}

// Our model's reach: a frame alone is received iff its power passes the preamble floor
// (-82 dBm; the SNR there is 12 dB, where the table's PER is 0), i.e. up to
// d = 10^((16.0206 - 46.6777 + 82) / 30) = 51.45 m. A lone frame lasts 160 us on the air.
TEST(TrafficRun, ALonePairInReachDeliversEveryFrameAndBeyondTheReachNone) {
  const double reach = std::pow(10.0, (16.0206 - 46.6777 + 82) / 30);
  const TrafficResult in = run_traffic(pair(40));
  EXPECT_NEAR(in.reach_m, reach, 1e-6);
  EXPECT_EQ(in.frames, 100u);
  EXPECT_EQ(in.radio.frames, 100u);
  EXPECT_EQ(in.radio.airtime_ns, 100u * 160'000);
  EXPECT_EQ(in.expected, 100u);  // node 1 is in reach; node 1 sends nothing
  EXPECT_EQ(in.delivered, 100u);
  EXPECT_EQ(in.delivery_ratio, 1.0);

  const TrafficResult edge_in = run_traffic(pair(reach - 0.05));
  EXPECT_EQ(edge_in.delivered, 100u);

  const TrafficResult out = run_traffic(pair(reach + 0.05));
  EXPECT_EQ(out.expected, 0u);  // out of reach: nothing expected
  ASSERT_EQ(out.pairs.size(), 2u);
  EXPECT_EQ(out.pairs[0].delivered(), 0u);
  // Decided by the air: too weak for the preamble even alone.
  EXPECT_EQ(out.pairs[0].fate[static_cast<std::size_t>(Fate::below_sensitivity)], 100u);
}

// Two senders 5 ms apart in phase, each every 10 ms: their frames (160 us + DIFS) never
// overlap, so each delivers everything to the other and to a listener.
TEST(TrafficRun, StaggeredSendersThatNeverOverlapDeliverEverything) {
  const Workload w = parse_workload(
      "duration_s 1\nmpdu_bytes 200\nnode 0 0 0 0.001 0.010\nnode 1 3 0 0.006 0.010\nnode 2 0 3 0 0\n", "stag");
  const TrafficResult r = run_traffic(w);
  EXPECT_EQ(r.frames, 200u);
  EXPECT_EQ(r.expected, 400u);
  EXPECT_EQ(r.delivered, 400u);
}

}  // namespace

// Poisson senders: node 0 sends at rate 1 / 10 ms for 20 s, from a keyed stream. Over 20 s
// the count is Poisson with mean 2000 (sd 45); the same seed gives the same sends, another
// seed others; the periodic file sends exactly 2000.
TEST(TrafficRun, APoissonSenderSendsAtItsMeanRateFromItsKeyedStream) {
  const std::string nodes = "node 0 0 0 0 0.010\nnode 1 10 0 0 0\n";
  const Workload periodic = parse_workload("duration_s 20\nmpdu_bytes 100\n" + nodes, "p");
  const Workload poisson = parse_workload("duration_s 20\nmpdu_bytes 100\narrivals poisson\n" + nodes, "q");
  EXPECT_FALSE(periodic.poisson);
  EXPECT_TRUE(poisson.poisson);
  EXPECT_EQ(run_traffic(periodic).frames, 2000u);
  TrafficOptions o;
  o.seed = 3;
  const TrafficResult a = run_traffic(poisson, o);
  EXPECT_NEAR(static_cast<double>(a.frames), 2000.0, 4 * 45.0);
  EXPECT_NE(a.frames, 2000u);
  EXPECT_EQ(run_traffic(poisson, o).frames, a.frames);
  o.seed = 4;
  EXPECT_NE(run_traffic(poisson, o).frames, a.frames);
  // Alone on the air every frame is delivered, whatever the gaps.
  EXPECT_EQ(a.delivered, a.frames);
}

// A Poisson gap can be any size: one far past the end stops the sender, it never wraps
// the clock (periods up to the parser's 1e6 s, many seeds); larger values are refused.
TEST(TrafficRun, APoissonGapBeyondTheEndStopsTheSenderAndHugeTimesAreRefused) {
  const Workload w = parse_workload("duration_s 0.1\nmpdu_bytes 100\narrivals poisson\nnode 0 0 0 0 999999\nnode 1 10 0 0.05 999999\n", "big");
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    TrafficOptions o;
    o.seed = seed;
    EXPECT_LE(run_traffic(w, o).frames, 2u) << seed;
  }
  EXPECT_EQ(error_of("duration_s 1\nmpdu_bytes 100\nnode 0 0 0 0 5e9\n"), "w.txt:3: period_s must be at most 1e6 s");
  EXPECT_EQ(error_of("duration_s 1\nmpdu_bytes 100\nnode 0 0 0 2e6 0.01\n"), "w.txt:3: offset_s must be at most 1e6 s");
  EXPECT_EQ(error_of("duration_s 1e7\n"), "w.txt:1: duration_s must be at most 1e6 s");
  // A coordinate whose distances overflow (the fuzzer's first finding on this target).
  EXPECT_EQ(error_of("duration_s 1\nmpdu_bytes 100\nnode 0 01e308 0 0 0.002\n"), "w.txt:3: x_m must be within +-1e6 m");
  EXPECT_EQ(error_of("duration_s 1\nmpdu_bytes 100\nnode 0 0 -2e6 0 0.002\n"), "w.txt:3: y_m must be within +-1e6 m");
}
