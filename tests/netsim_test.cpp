// Tests of the simulated network: model statistics (fixed seeds, derived bounds) and
// mechanics (range, bandwidth, topology events, keyed draws).
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "dmpc/core/simulation.hpp"
#include "dmpc/core/trace.hpp"
#include "dmpc/netsim/medium.hpp"

using namespace dmpc;
using namespace dmpc::netsim;
using namespace dmpc::literals;

namespace {
struct Inbox final : Receiver {
  std::vector<std::pair<Time, std::uint64_t>> got;  // (arrival, message id)
  Simulation* sim = nullptr;
  void on_receive(const Delivery& d) override { got.emplace_back(sim->now(), d.message_id); }
};

struct Net {
  Simulation sim;
  MemorySink trace;
  std::unique_ptr<Medium> medium;
  std::vector<std::unique_ptr<Inbox>> boxes;
  Net(const MediumConfig& cfg, std::vector<Point> pts) {
    medium = std::make_unique<Medium>(sim, cfg, trace);
    for (auto p : pts) {
      boxes.push_back(std::make_unique<Inbox>());
      boxes.back()->sim = &sim;
      medium->add_node(p, *boxes.back());
    }
  }
  Bytes bytes(std::size_t n = 60) { return std::make_shared<const std::string>(n, 'x'); }
  // The fates of one receiver in trace order.
  std::vector<std::string> fates(NodeId src, NodeId dst) const {
    std::vector<std::string> out;
    for (const auto& r : trace.records())
      if (r.kind == "msg.rx" && r.node == src && r.peer == dst) out.push_back(r.cause);
    return out;
  }
};

MediumConfig base() {
  MediumConfig c;
  c.range.range = 1.0;
  c.seed = 99;
  return c;
}

// Sends n broadcasts from node 0, one per microsecond.
void pump(Net& n, int count, NodeId src = 0) {
  for (int i = 0; i < count; ++i) {
    n.sim.schedule_at(Time::from_ns(1000 * static_cast<std::int64_t>(i)), [&n, src] { n.medium->broadcast(src, n.bytes(), {}); });
  }
  n.sim.run();
}
}  // namespace

TEST(Loss, BernoulliRateMatchesPWithinFiveSigma) {
  // n = 100000 independent trials with p = 0.1: the loss fraction has sd sqrt(p(1-p)/n)
  // ~ 9.5e-4; we accept 5 sd. The fixed seed makes the test deterministic.
  MediumConfig c = base();
  c.loss.model = LossKind::bernoulli;
  c.loss.p = 0.1;
  Net n(c, {{0, 0}, {0.5, 0}});
  const int N = 100000;
  pump(n, N);
  const double lost = static_cast<double>(n.trace.count("msg.rx", "random_loss")) / N;
  EXPECT_NEAR(lost, 0.1, 5 * std::sqrt(0.09 / N));
  EXPECT_EQ(n.trace.count("msg.rx", "random_loss") + n.trace.count("msg.rx", "delivered"), static_cast<std::size_t>(N));
  EXPECT_EQ(n.boxes[1]->got.size(), n.trace.count("msg.rx", "delivered"));
}

TEST(Loss, GilbertElliottHasTheStationaryLossAndMeanBurstLength) {
  // Mean loss L = 0.1, mean burst b = 5: r = 1/b = 0.2, p = L r / (1 - L) = 1/45. The loss
  // indicator is a two-state chain with second eigenvalue lambda = 1 - p - r = 0.7778, so
  // the sample mean of n messages has variance ~ L(1-L)/n * (1+lambda)/(1-lambda)
  // (= 8x the i.i.d. value). Bursts are geometric with mean 1/r = 5 and variance
  // (1-r)/r^2 = 20; with ~n L / b bursts their mean has sd sqrt(20 / bursts). 5 sd each.
  MediumConfig c = base();
  c.loss = LossConfig::gilbert_elliott_from_mean(0.1, 5);
  EXPECT_NEAR(c.loss.p_good_to_bad, 1.0 / 45, 1e-15);
  EXPECT_NEAR(c.loss.stationary_loss(), 0.1, 1e-15);
  Net n(c, {{0, 0}, {0.5, 0}});
  const int N = 200000;
  pump(n, N);
  const auto f = n.fates(0, 1);
  ASSERT_EQ(f.size(), static_cast<std::size_t>(N));
  int lost = 0, bursts = 0, run = 0;
  long burst_total = 0;
  for (const auto& x : f) {
    const bool l = x != "delivered";
    EXPECT_TRUE(x == "delivered" || x == "burst_loss") << "loss 0 in Good: every loss is a burst loss";
    lost += l;
    if (l) ++run;
    else if (run) {
      ++bursts;
      burst_total += run;
      run = 0;
    }
  }
  const double lambda = 1 - 1.0 / 45 - 0.2;
  EXPECT_NEAR(static_cast<double>(lost) / N, 0.1, 5 * std::sqrt(0.09 / N * (1 + lambda) / (1 - lambda)));
  ASSERT_GT(bursts, 1000);
  EXPECT_NEAR(static_cast<double>(burst_total) / bursts, 5.0, 5 * std::sqrt(20.0 / bursts));
}

class LatencyStats : public ::testing::TestWithParam<std::tuple<JitterKind, double, double>> {};

TEST_P(LatencyStats, DelayHasTheModelsMeanAndVariance) {
  // base 20 ms, jitter j = 4 ms. Expected (mean, variance):
  //   uniform +-j:                  (base, j^2/3)
  //   normal sd j, truncated +-3j:  (base, 0.97334 j^2)   [1 - 6 phi(3) / (2 Phi(3) - 1)]
  //   exponential mean j:           (base + j, j^2)
  // Sample mean within 5 sd (sd = sqrt(var / n)); sample variance within 5 sd of its
  // estimator (sd ~ var sqrt((kurtosis - 1) / n), kurtosis <= 9).
  const auto [kind, mean, var] = GetParam();
  MediumConfig c = base();
  c.latency = {0.020, kind, 0.004};
  Net n(c, {{0, 0}, {0.5, 0}});
  const int N = 50000;
  pump(n, N);
  std::vector<double> d;
  for (const auto& r : n.trace.records())
    if (r.kind == "msg.rx" && r.cause == "delivered") d.push_back(r.v[0]);
  ASSERT_EQ(d.size(), static_cast<std::size_t>(N));
  double m = 0, s = 0, lo = 1e9;
  for (double x : d) m += x, lo = std::min(lo, x);
  m /= N;
  for (double x : d) s += (x - m) * (x - m);
  s /= N - 1;
  EXPECT_NEAR(m, mean, 5 * std::sqrt(var / N));
  EXPECT_NEAR(s, var, 5 * var * std::sqrt(8.0 / N));
  EXPECT_GE(lo, 0.0);
}
INSTANTIATE_TEST_SUITE_P(Models, LatencyStats,
                         ::testing::Values(std::make_tuple(JitterKind::uniform, 0.020, 0.004 * 0.004 / 3),
                                           std::make_tuple(JitterKind::normal, 0.020, 0.97334 * 0.004 * 0.004),
                                           std::make_tuple(JitterKind::exponential, 0.024, 0.004 * 0.004)));

TEST(Range, UnitDiskDeliversWithinRangeOnly) {
  Net n(base(), {{0, 0}, {0.99, 0}, {1.01, 0}, {5, 0}});
  pump(n, 10);
  EXPECT_EQ(n.fates(0, 1), std::vector<std::string>(10, "delivered"));
  EXPECT_EQ(n.fates(0, 2), std::vector<std::string>(10, "out_of_range"));
  EXPECT_TRUE(n.fates(0, 3).empty()) << "beyond the trace radius (2 x range) a node is no receiver";
}

TEST(Range, TheReceiversOfABroadcastFollowEveryMoveOfTheSenderOrOfAnyOtherNode) {
  // The medium keeps a node's receivers between broadcasts until a node moves: a move of
  // the sender, of a receiver, or of a node that was not one must all show at the next
  // broadcast; standing still (the same position set again) changes nothing.
  Net n(base(), {{0, 0}, {0.5, 0}, {1.5, 0}, {9, 0}});
  const auto fates_now = [&] {
    n.trace = MemorySink{};
    n.medium->broadcast(0, n.bytes(), {});
    std::vector<std::string> f;
    for (NodeId d = 1; d <= 3; ++d) f.push_back(n.fates(0, d).empty() ? "-" : n.fates(0, d)[0]);
    return f;
  };
  using V = std::vector<std::string>;
  EXPECT_EQ(fates_now(), (V{"delivered", "out_of_range", "-"}));
  n.medium->set_position(3, {0.9, 0});  // a non-receiver comes within range
  EXPECT_EQ(fates_now(), (V{"delivered", "out_of_range", "delivered"}));
  n.medium->set_position(1, {1.2, 0});  // a receiver moves out of range, not of the trace radius
  EXPECT_EQ(fates_now(), (V{"out_of_range", "out_of_range", "delivered"}));
  n.medium->set_position(0, {1.0, 0});  // the sender moves: node 2 at 0.5 m, node 3 at 0.1 m
  EXPECT_EQ(fates_now(), (V{"delivered", "delivered", "delivered"}));
  n.medium->set_position(0, {1.0, 0});  // the same position: the same receivers
  EXPECT_EQ(fates_now(), (V{"delivered", "delivered", "delivered"}));
  n.medium->set_position(0, {20, 0});  // far from all: no receiver
  EXPECT_EQ(fates_now(), (V{"-", "-", "-"}));
}

TEST(Range, NodesFarOutsideTheGridShareAnEdgeCellAndStillGetTheirTrueFates) {
  // Positions whose cell index does not fit the grid (1e300 m, and beyond 2^30 cells of
  // 2 m) are clamped to an edge cell: the receiver set still follows the true distance.
  // Two nodes far out but 0.5 m apart hear each other; the origin hears neither.
  Net n(base(), {{0, 0}, {1e300, 0}, {3e9, 0}, {3e9 + 0.5, 0}});
  pump(n, 3, 2);
  EXPECT_EQ(n.fates(2, 3), std::vector<std::string>(3, "delivered"));
  EXPECT_TRUE(n.fates(2, 0).empty());
  EXPECT_TRUE(n.fates(2, 1).empty());
}

TEST(Range, LinearFalloffDeliversWithTheStatedProbability) {
  // full = 0.5, edge = 0.2, range 1: at d = 0.75 the delivery probability is
  // 1 - 0.8 * 0.25/0.5 = 0.6. n = 40000, 5 sd = 5 sqrt(0.24 / n).
  MediumConfig c = base();
  c.range = {RangeKind::linear, 1.0, 0.5, 0.2};
  Net n(c, {{0, 0}, {0.75, 0}, {0.4, 0}});
  const int N = 40000;
  pump(n, N);
  const auto f = n.fates(0, 1);
  const double ok = static_cast<double>(std::count(f.begin(), f.end(), "delivered")) / N;
  EXPECT_NEAR(ok, 0.6, 5 * std::sqrt(0.24 / N));
  const auto g = n.fates(0, 2);
  EXPECT_EQ(std::count(g.begin(), g.end(), "delivered"), N) << "within full_m always delivered";
}

TEST(Topology, OneWayLinkDownMakesTheLinkAsymmetric) {
  Net n(base(), {{0, 0}, {0.5, 0}});
  n.medium->set_link_up(0, 1, false);
  n.medium->broadcast(0, n.bytes(), {});
  n.medium->broadcast(1, n.bytes(), {});
  n.sim.run();
  EXPECT_EQ(n.fates(0, 1), std::vector<std::string>{"link_down"});
  EXPECT_EQ(n.fates(1, 0), std::vector<std::string>{"delivered"});
  n.medium->set_link_up(0, 1, true);
  n.medium->broadcast(0, n.bytes(), {});
  EXPECT_EQ(n.fates(0, 1), (std::vector<std::string>{"link_down", "delivered"}));
}

TEST(Topology, NodeDownAndPartitionDropWithTheirCauses) {
  Net n(base(), {{0, 0}, {0.5, 0}, {0, 0.5}});
  n.medium->set_node_up(2, false);
  n.medium->set_partition({0, 1, 0});
  n.medium->broadcast(0, n.bytes(), {});
  EXPECT_EQ(n.fates(0, 1), std::vector<std::string>{"link_down"});
  EXPECT_EQ(n.fates(0, 2), std::vector<std::string>{"node_down"});
  n.medium->set_partition({});
  n.medium->set_node_up(2, true);
  n.medium->broadcast(0, n.bytes(), {});
  EXPECT_EQ(n.fates(0, 1), (std::vector<std::string>{"link_down", "delivered"}));
  EXPECT_EQ(n.fates(0, 2), (std::vector<std::string>{"node_down", "delivered"}));
}

TEST(Topology, ADownNodeOrLinkBeyondRangeIsOutOfRangeNotALoss) {
  // Range is decided first: a receiver beyond range is not a neighbour, whether it or the
  // link is down, so that node_down and link_down (losses) count only neighbours.
  Net n(base(), {{0, 0}, {0.5, 0}, {1.5, 0}, {0, 1.5}});
  n.medium->set_node_up(1, false);
  n.medium->set_node_up(2, false);
  n.medium->set_link_up(0, 3, false);
  n.medium->broadcast(0, n.bytes(), {});
  EXPECT_EQ(n.fates(0, 1), std::vector<std::string>{"node_down"}) << "within range";
  EXPECT_EQ(n.fates(0, 2), std::vector<std::string>{"out_of_range"}) << "down, but beyond range";
  EXPECT_EQ(n.fates(0, 3), std::vector<std::string>{"out_of_range"}) << "link down, but beyond range";
  EXPECT_EQ(n.medium->stats().fate[static_cast<std::size_t>(netsim::Fate::node_down)], 1u);
  EXPECT_EQ(n.medium->stats().fate[static_cast<std::size_t>(netsim::Fate::link_down)], 0u);
}

TEST(Topology, ReceiverThatCrashesWhileAMessageIsInFlightGetsNodeDownAtArrival) {
  MediumConfig c = base();
  c.latency.base_s = 0.010;
  Net n(c, {{0, 0}, {0.5, 0}});
  n.medium->broadcast(0, n.bytes(), {});
  n.sim.schedule_at(Time::from_ns(5'000'000), [&] { n.medium->set_node_up(1, false); });
  n.sim.run();
  EXPECT_EQ(n.fates(0, 1), std::vector<std::string>{"node_down"});
  EXPECT_TRUE(n.boxes[1]->got.empty());
  EXPECT_EQ(n.trace.records().back().t.ns(), 10'000'000) << "decided at the arrival time";
}

TEST(Bandwidth, SerializationDelaysAndQueueLimit) {
  // 60 bytes at 1 Mbit/s take 480 us; with 10 us latency, three back-to-back broadcasts
  // arrive at 490, 970 and 1450 us. With queue_limit 1 the third finds one waiting and is
  // dropped (queue_full).
  MediumConfig c = base();
  c.bandwidth_bps = 1e6;
  c.latency.base_s = 10e-6;
  Net n(c, {{0, 0}, {0.5, 0}});
  for (int i = 0; i < 3; ++i) n.medium->broadcast(0, n.bytes(60), {});
  n.sim.run();
  ASSERT_EQ(n.boxes[1]->got.size(), 3u);
  EXPECT_EQ(n.boxes[1]->got[0].first.ns(), 490'000);
  EXPECT_EQ(n.boxes[1]->got[1].first.ns(), 970'000);
  EXPECT_EQ(n.boxes[1]->got[2].first.ns(), 1'450'000);
  c.queue_limit = 1;
  Net q(c, {{0, 0}, {0.5, 0}});
  for (int i = 0; i < 3; ++i) q.medium->broadcast(0, q.bytes(60), {});
  q.sim.run();
  // Drops are traced when decided (at send time), deliveries at arrival: match by id.
  std::map<std::int64_t, std::string> by_id;
  for (const auto& r : q.trace.records())
    if (r.kind == "msg.rx") by_id[r.a] = r.cause;
  EXPECT_EQ(by_id, (std::map<std::int64_t, std::string>{{1, "delivered"}, {2, "delivered"}, {3, "queue_full"}}));
}

TEST(Draws, FatesOnALinkDoNotShiftWhenOtherTrafficIsAdded) {
  // Same seed; in the second run node 2 also transmits, interleaved with node 0, and node 3
  // is an extra receiver of node 0. Expectation: the fates and delays on link 0 -> 1 are
  // identical message by message, for Bernoulli, Gilbert-Elliott and jittered latency.
  for (const LossKind model : {LossKind::bernoulli, LossKind::gilbert_elliott}) {
    MediumConfig c = base();
    c.loss.model = model;
    c.loss.p = 0.3;
    c.loss.p_good_to_bad = 0.1;
    c.loss.p_bad_to_good = 0.3;
    c.latency = {0.001, JitterKind::exponential, 0.002};
    auto run = [&](bool extra) {
      Net n(c, {{0, 0}, {0.5, 0}, {0.2, 0.2}, {0, 0.6}});
      for (int i = 0; i < 2000; ++i) {
        n.sim.schedule_at(Time::from_ns(100'000 * i), [&n] { n.medium->broadcast(0, n.bytes(), {}); });
        if (extra) n.sim.schedule_at(Time::from_ns(100'000 * i + 10), [&n] { n.medium->broadcast(2, n.bytes(), {}); });
      }
      n.sim.run();
      std::vector<std::pair<std::string, double>> out;
      for (const auto& r : n.trace.records())
        if (r.kind == "msg.rx" && r.node == 0 && r.peer == 1) out.emplace_back(r.cause, r.v[0]);
      return out;
    };
    const auto a = run(false), b = run(true);
    ASSERT_EQ(a.size(), 2000u);
    EXPECT_EQ(a, b) << to_string(model);
  }
}

TEST(Trace, EveryBroadcastAndEveryDecisionIsRecordedWithItsCause) {
  MediumConfig c = base();
  c.loss.model = LossKind::bernoulli;
  c.loss.p = 0.5;
  Net n(c, {{0, 0}, {0.5, 0}, {1.5, 0}});
  n.medium->broadcast(0, n.bytes(33), {2, 7, 3});
  const auto& rs = n.trace.records();
  ASSERT_EQ(rs.size(), 3u);  // tx, then one rx decision per receiver (1 and 2)
  EXPECT_EQ(rs[0].kind, "msg.tx");
  EXPECT_EQ(rs[0].c, 33);
  const MessageMeta m = MessageMeta::unpack(rs[0].b);
  EXPECT_EQ(m.kind, 2u);
  EXPECT_EQ(m.cycle, 7u);
  EXPECT_EQ(m.iteration, 3u);
  EXPECT_EQ(rs[2].cause, "out_of_range");
  EXPECT_EQ(n.medium->stats().offered, 2u);
}

// The Path is the one decision chain of both runtimes (the Medium and the live transport):
// the first stage that stops a message names its fate, in the order range, node, link,
// queue, loss. Each query below fails every stage from one point on; the fate must be the
// earliest failing stage's.
TEST(Path, TheFirstFailingStageInTheChainNamesTheFate) {
  LossConfig certain_loss;
  certain_loss.model = LossKind::bernoulli;
  certain_loss.p = 1.0;
  Path path(RangeConfig{.range = 1.0}, certain_loss, LatencyConfig{});
  const PathQuery all_fail{.src = 0, .dst = 1, .distance = 2.0, .key = LinkDraw{1, 0, 1, 0}, .src_up = false, .dst_up = false,
                           .link_up = false, .queue_full = true};
  PathQuery q = all_fail;
  EXPECT_EQ(path.decide(q).fate, Fate::out_of_range);
  q.distance = 0.5;
  EXPECT_EQ(path.decide(q).fate, Fate::node_down);
  q.src_up = true;
  EXPECT_EQ(path.decide(q).fate, Fate::node_down);  // the receiver is still down
  q.dst_up = true;
  EXPECT_EQ(path.decide(q).fate, Fate::link_down);
  q.link_up = true;
  EXPECT_EQ(path.decide(q).fate, Fate::queue_full);
  q.queue_full = false;
  EXPECT_EQ(path.decide(q).fate, Fate::random_loss);
}

// A recorded decision replaces the loss model's, and its latency draw the latency model's;
// a recorded message that never reached the loss stage (no `loss`) leaves the models to decide.
TEST(Path, ARecordedNetworkImposesOnlyTheLossDecisionAndTheLatencyDraw) {
  struct Oracle final : FateOracle {
    std::optional<RecordedFate> rec;
    std::optional<RecordedFate> do_lookup(NodeId, NodeId, MessageMeta) const override { return rec; }
  } oracle;
  Path path(RangeConfig{.range = 1.0}, LossConfig{}, LatencyConfig{.base_s = 0.010});
  path.set_oracle(&oracle);
  PathQuery q{.src = 0, .dst = 1, .distance = 0.5, .key = LinkDraw{1, 0, 1, 0}};
  oracle.rec = RecordedFate{.loss = Fate::burst_loss, .latency = {}};
  PathDecision d = path.decide(q);
  EXPECT_EQ(d.fate, Fate::burst_loss);
  EXPECT_TRUE(d.imposed);
  oracle.rec = RecordedFate{.loss = Fate::delivered, .latency = Duration::nanoseconds(3'000'000)};
  d = path.decide(q);
  EXPECT_EQ(d.fate, Fate::delivered);
  EXPECT_EQ(d.latency.ns(), 3'000'000);
  oracle.rec = RecordedFate{};  // recorded, but stopped before the loss stage
  d = path.decide(q);
  EXPECT_FALSE(d.imposed);
  EXPECT_EQ(d.latency.ns(), 10'000'000);
  // A deterministic stage of this run still comes first: the recorded fate does not override it.
  oracle.rec = RecordedFate{.loss = Fate::delivered, .latency = {}};
  q.link_up = false;
  EXPECT_EQ(path.decide(q).fate, Fate::link_down);
}
