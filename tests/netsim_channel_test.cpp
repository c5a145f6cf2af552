// The shared wireless channel (netsim/radio.hpp, mac/dcf.hpp, mac/tdma.hpp) against the
// models it must reproduce: airtime on the air, Bianchi's saturated broadcast without
// backoff doubling, the synchronised one-shot burst, TDMA's collision-free slots, and the
// keyed draws' independence from thread count and run order.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <map>
#include <numbers>
#include <optional>
#include <tuple>

#include "dmpc/core/simulation.hpp"
#include "dmpc/core/trace.hpp"
#include "dmpc/netsim/medium.hpp"

using namespace dmpc;
using namespace dmpc::netsim;

namespace {

struct Count final : Receiver {
  std::uint64_t got = 0;
  void on_receive(const Delivery&) override { ++got; }
};

// n nodes on a circle of radius 1 m (all in reach of each other, powers equal within
// 0.1 dB), a logical range that takes them all in, 802.11a at 6 Mb/s, the paper's
// log-distance path loss, the SINR-threshold rule (no capture: two overlapping frames fail).
struct Cluster {
  Simulation sim;
  NullSink trace;
  std::unique_ptr<Medium> medium;
  std::vector<std::unique_ptr<Count>> boxes;
  Cluster(int n, const RadioConfig& radio, std::uint64_t seed = 7) {
    MediumConfig c;
    c.range.range = 100;
    c.seed = seed;
    c.radio = radio;
    medium = std::make_unique<Medium>(sim, c, trace);
    for (int i = 0; i < n; ++i) {
      boxes.push_back(std::make_unique<Count>());
      const double a = 2 * std::numbers::pi * i / n;
      medium->add_node({std::cos(a), std::sin(a)}, *boxes.back());
    }
  }
  Bytes payload(std::size_t n) const { return std::make_shared<const std::string>(n, 'x'); }
  // Delivered receptions over all decided ones, so far.
  double delivery() const {
    const auto& s = medium->stats();
    std::uint64_t all = 0;
    for (auto v : s.fate) all += v;
    return all ? static_cast<double>(s.fate[0]) / static_cast<double>(all) : 0.0;
  }
};

RadioConfig dcf(std::uint32_t cw, bool eifs, mac::AccessRule rule, mac::SlotCounting counting = mac::SlotCounting::dcf) {
  RadioConfig r;
  r.dcf.counting = counting;
  r.mac = MacKind::dcf;
  r.dcf.cw = cw;
  r.dcf.eifs = eifs;
  r.dcf.rule = rule;
  // The saturated cases fill every queue at t = 0 with more than the run can send: an
  // unlimited backlog, as Bianchi's model assumes, so no frame may expire either.
  r.dcf.queue_limit = 0;
  r.dcf.max_delay = Duration{};
  r.phy.rule = phy::DecisionRule::sinr_threshold;
  r.phy.sinr_threshold_db = 10;
  return r;
}

struct SaturatedCase {
  int n;
  std::uint32_t cw;
};

class Saturated : public ::testing::TestWithParam<SaturatedCase> {};

// Bianchi (2000) with a constant window (broadcast frames are never retried, so CW never
// doubles): every station transmits in a slot with probability tau = 2 / (CW + 2), and a
// frame reaches a given receiver iff none of the n - 1 others (the receiver included, half
// duplex) transmits in the same slot: delivery = (1 - tau)^(n - 1). The model assumes every
// station waits the same after a busy medium, so EIFS is off. Every node holds a frame at
// all times (its queue is filled far beyond what the run can send).
TEST_P(Saturated, BroadcastDeliveryMatchesBianchiWithoutBackoffDoubling) {
  const int n = GetParam().n;  // not a structured binding: clang 14 cannot capture one
  const std::uint32_t cw = GetParam().cw;
  // Pooled over four seeds: one seed's delivery has a standard deviation of about 1 %
  // relative at n = 20 (measured over seeds 1..7: -2.0 .. +1.5 %), so that a single seed
  // would miss 2 % now and then by chance alone; four put 2 % at about 4 sigma.
  std::uint64_t delivered = 0, decided = 0, frames_on_air = 0;
  for (std::uint64_t seed : {1, 2, 3, 4}) {
    Cluster c(n, dcf(cw, false, mac::AccessRule::ns3, mac::SlotCounting::edca), seed);
    const int frames = 800'000 / n + 1'000;
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < frames; ++k) c.medium->broadcast(i, c.payload(100), {});
    // Stop while every queue still holds frames (a frame takes >= 242 us on the air + DIFS).
    c.sim.run_until(Time::from_ns(static_cast<std::int64_t>(frames * 0.5 * 250e3)));
    for (auto v : c.medium->stats().fate) decided += v;
    delivered += c.medium->stats().fate[0];
    frames_on_air += c.medium->radio()->stats().frames;
  }
  const double tau = 2.0 / (cw + 2.0);
  const double expected = std::pow(1 - tau, n - 1);
  const double got = static_cast<double>(delivered) / static_cast<double>(decided);
  EXPECT_NEAR(got, expected, 0.02 * expected) << "got " << got << " expected " << expected << " n " << n << " cw " << cw << " frames " << frames_on_air;
}

INSTANTIATE_TEST_SUITE_P(Channel, Saturated,
                         ::testing::Values(SaturatedCase{2, 15}, SaturatedCase{5, 15}, SaturatedCase{10, 15}, SaturatedCase{20, 15},
                                           SaturatedCase{2, 31}, SaturatedCase{5, 31}, SaturatedCase{10, 31}, SaturatedCase{20, 31},
                                           SaturatedCase{2, 63}, SaturatedCase{5, 63}, SaturatedCase{10, 63},
                                           SaturatedCase{20, 63}),
                         [](const auto& info) { return "n" + std::to_string(info.param.n) + "_cw" + std::to_string(info.param.cw); });

struct BurstCase {
  int n;
  std::uint32_t cw;
};
class Burst : public ::testing::TestWithParam<BurstCase> {};

// A synchronised one-shot burst: every node queues one frame at the same instant and each
// draws a backoff b uniform in [0, CW] (the always_backoff rule). All count the same idle
// slots and freeze on the same busy periods, so a frame collides iff another node drew the
// same b: it reaches a receiver with probability (CW / (CW + 1))^(n - 1). EIFS is off, so
// that every node waits the same after a busy medium. The bursts are 20 ms apart, long
// enough for every queue to drain and every post-backoff to run out.
TEST_P(Burst, DeliveryMatchesTheChanceThatNoOtherNodeDrewTheSameSlot) {
  const int n = GetParam().n;  // not a structured binding: clang 14 cannot capture one
  const std::uint32_t cw = GetParam().cw;
  Cluster c(n, dcf(cw, false, mac::AccessRule::always_backoff));
  const int bursts = 60'000 / n;
  for (int b = 0; b < bursts; ++b)
    c.sim.schedule_at(Time::from_ns(20'000'000LL * (b + 1)), [&c, n] {
      for (int i = 0; i < n; ++i) c.medium->broadcast(i, c.payload(100), {});
    });
  c.sim.run();
  const double expected = std::pow(cw / (cw + 1.0), n - 1);
  EXPECT_NEAR(c.delivery(), expected, 0.02 * expected) << "n " << n << " cw " << cw;
}

INSTANTIATE_TEST_SUITE_P(Channel, Burst,
                         ::testing::Values(BurstCase{2, 15}, BurstCase{5, 15}, BurstCase{10, 15}, BurstCase{5, 31},
                                           BurstCase{10, 63}, BurstCase{20, 63}),
                         [](const auto& info) { return "n" + std::to_string(info.param.n) + "_cw" + std::to_string(info.param.cw); });

// ns-3's rule for a frame that finds an idle medium and no backoff pending: it goes out
// DIFS later, without a backoff, so nodes that queue at the same instant always collide;
// the delay of a lone frame is exactly DIFS + airtime (34 us + 20 us + ceil((16 + 6 +
// 8 * 136) / 24) * 4 us = 242 us for a 100-byte payload, 136 bytes on the air at 6 Mb/s).
TEST(Channel, AFrameQueuedOnAnIdleMediumLeavesAfterDifsAndSynchronisedOnesAllCollide) {
  Cluster lone(2, dcf(15, true, mac::AccessRule::ns3));
  Time got{};
  struct At final : Receiver {
    Simulation* sim;
    Time* at;
    void on_receive(const Delivery&) override { *at = sim->now(); }
  } at;
  at.sim = &lone.sim;
  at.at = &got;
  // Replace node 1's receiver: a fresh medium with the timing receiver.
  Simulation sim;
  NullSink trace;
  MediumConfig mc;
  mc.range.range = 100;
  mc.radio = dcf(15, true, mac::AccessRule::ns3);
  Medium m(sim, mc, trace);
  Count quiet;
  at.sim = &sim;
  m.add_node({0, 0}, quiet);
  m.add_node({1, 0}, at);
  sim.schedule_at(Time::from_ns(5'000'000), [&] { m.broadcast(0, lone.payload(100), {}); });  // initial backoffs have run out
  sim.run();
  EXPECT_EQ((got - Time::from_ns(5'000'000)).ns(), 242'000);
  EXPECT_EQ(m.radio()->airtime(100).ns(), 208'000);

  Cluster sync(5, dcf(15, true, mac::AccessRule::ns3));
  for (int b = 0; b < 20; ++b)
    sync.sim.schedule_at(Time::from_ns(10'000'000LL * (b + 1)), [&sync] {
      for (int i = 0; i < 5; ++i) sync.medium->broadcast(i, sync.payload(100), {});
    });
  sync.sim.run();
  EXPECT_EQ(sync.medium->stats().fate[0], 0u);
  EXPECT_EQ(sync.medium->stats().fate[static_cast<std::size_t>(Fate::half_duplex)] +
                sync.medium->stats().fate[static_cast<std::size_t>(Fate::collision)] +
                sync.medium->stats().fate[static_cast<std::size_t>(Fate::preamble_missed)],
            20u * 5 * 4);
}

// TDMA: one slot per node, so no two frames ever overlap and every frame is delivered,
// however synchronised the senders; a frame waits for its node's slot.
TEST(Channel, TdmaNeverCollidesAndAFrameWaitsForItsNodesSlot) {
  RadioConfig r;
  r.mac = MacKind::tdma;
  r.tdma_slot_bytes = 200;
  r.tdma_guard = Duration::nanoseconds(10'000);
  Cluster c(8, r);
  for (int b = 0; b < 50; ++b)
    c.sim.schedule_at(Time::from_ns(50'000'000LL * b), [&c] {
      for (int i = 0; i < 8; ++i)
        for (int k = 0; k < 3; ++k) c.medium->broadcast(i, c.payload(150), {});
    });
  c.sim.run();
  EXPECT_EQ(c.delivery(), 1.0);
  EXPECT_EQ(c.medium->stats().fate[0], 50u * 8 * 3 * 7);
  // A frame larger than the slot cannot be sent.
  c.medium->broadcast(0, c.payload(300), {});
  c.sim.run();
  EXPECT_EQ(c.medium->stats().fate[static_cast<std::size_t>(Fate::mac_queue_full)], 7u);
}

// Every draw is keyed (backoff, reception, fading): the same seed gives the same fates, and
// another seed other ones.
TEST(Channel, TheSameSeedGivesTheSameFatesAndAnotherSeedOthers) {
  auto run = [](std::uint64_t seed) {
    RadioConfig r = dcf(15, true, mac::AccessRule::always_backoff);
    r.fading = FadingKind::rayleigh;
    Cluster c(10, r, seed);
    for (int b = 0; b < 200; ++b)
      c.sim.schedule_at(Time::from_ns(5'000'000LL * (b + 1)), [&c] {
        for (int i = 0; i < 10; ++i) c.medium->broadcast(i, c.payload(100), {});
      });
    c.sim.run();
    return c.medium->stats().fate;
  };
  EXPECT_EQ(run(1), run(1));
  EXPECT_NE(run(1), run(2));
}

// ns-3's PHY tells the MAC of a Wi-Fi frame only when its 4 us preamble detection window
// ends (phy::PhyConfig::cca_after_detection). A and B queue on an idle medium, B `gap_us`
// later: neither takes a backoff (the ns3 rule), A goes out at +34 us and B's access is
// due at gap + 34 us. With the flag and a gap under 4 us, B does not know of A yet,
// transmits and both frames are lost everywhere: half duplex between A and B, and at a
// listener as far from both (SINR 0 dB < the 4 dB preamble threshold). A gap over 4 us,
// or the flag off, lets B defer, and all four receptions succeed.
TEST(Channel, AStationWhoseAccessFallsInAnotherFramesPreambleWindowTransmitsWhenCcaWaitsForDetection) {
  auto delivered = [](bool after_detection, std::int64_t gap_ns) {
    Simulation sim;
    NullSink trace;
    MediumConfig mc;
    mc.range.range = 100;
    mc.radio.mac = MacKind::dcf;
    mc.radio.phy.cca_after_detection = after_detection;
    Medium m(sim, mc, trace);
    Count a, b, l;
    m.add_node({0, 0}, a);
    m.add_node({2, 0}, b);
    m.add_node({1, 1.7}, l);
    const Bytes p = std::make_shared<const std::string>(64, 'x');
    sim.schedule_at(Time::from_ns(5'000'000), [&] { m.broadcast(0, p, {}); });  // initial backoffs have run out
    sim.schedule_at(Time::from_ns(5'000'000 + gap_ns), [&] { m.broadcast(1, p, {}); });
    sim.run();
    return m.stats().fate[0];
  };
  EXPECT_EQ(delivered(true, 2'000), 0u);
  EXPECT_EQ(delivered(true, 6'000), 4u);
  EXPECT_EQ(delivered(false, 2'000), 4u);
}

}  // namespace

namespace {
std::uint64_t fate_count(const Medium& m, Fate f) { return m.stats().fate[static_cast<std::size_t>(f)]; }
}  // namespace

// A sender that goes down with frames waiting (send jitter, MAC queue) transmits none of
// them: the air stays silent and each candidate gets node_down.
TEST(Channel, ASenderThatGoesDownWithFramesQueuedPutsNoneOnTheAir) {
  RadioConfig r = dcf(15, true, mac::AccessRule::always_backoff);
  r.send_jitter = Duration::nanoseconds(2'000'000);
  Cluster c(4, r);
  c.sim.schedule_at(Time::from_ns(5'000'000), [&c] {
    for (int k = 0; k < 6; ++k) c.medium->broadcast(0, c.payload(300), {});  // ~0.5 ms each on the air
    c.medium->broadcast(1, c.payload(100), {});
  });
  // Down 0.1 ms later: some of node 0's frames are still in their jitter, the rest queued
  // behind the first (which may already be on the air).
  c.sim.schedule_at(Time::from_ns(5'100'000), [&c] { c.medium->set_node_up(0, false); });
  c.sim.run();
  const RadioStats& s = c.medium->radio()->stats();
  EXPECT_LE(s.frames, 2u);  // node 1's frame, and at most node 0's first
  EXPECT_GE(s.sender_down, 5u);
  EXPECT_EQ(s.frames + s.sender_down, 7u);
  EXPECT_GE(fate_count(*c.medium, Fate::node_down), 5u * 3);
}

// A candidate's fate for a frame its signal never reached is judged when the frame goes on
// the air: a receiver down then stays node_down even if it is back up before the frame ends,
// and a link cut then is link_down.
TEST(Channel, AnUnreachedCandidatesReasonIsJudgedAtAirTimeNotAtTheFramesEnd) {
  RadioConfig r = dcf(15, true, mac::AccessRule::ns3);
  Cluster c(3, r);
  const Duration air = c.medium->radio()->airtime(1000);  // ~1.4 ms
  ASSERT_GT(air.ns(), 1'000'000);
  // The frame is queued at 5 ms on an idle medium and goes on the air at 5 ms + DIFS.
  c.sim.schedule_at(Time::from_ns(5'000'000), [&c] { c.medium->broadcast(0, c.payload(1000), {}); });
  c.sim.schedule_at(Time::from_ns(5'010'000), [&c] {  // before the air: within DIFS (34 us)
    c.medium->set_node_up(1, false);
  });
  c.sim.schedule_at(Time::from_ns(5'040'000), [&c] {  // on the air now: receiver 1 back, link 0->2 cut
    c.medium->set_node_up(1, true);
    c.medium->set_link_up(0, 2, false);
  });
  c.sim.run();
  // Node 1 was up at the broadcast (a candidate) but down when the frame went on the air.
  EXPECT_EQ(fate_count(*c.medium, Fate::node_down), 1u);
  EXPECT_EQ(fate_count(*c.medium, Fate::delivered), 1u);  // node 2: its link was up at air time
  EXPECT_EQ(fate_count(*c.medium, Fate::link_down), 0u);
}

// EDCA slot counting gives the busy period's extra slot only to a counter that was running
// when the medium turned busy: a backoff drawn during the busy period counts idle slots only.
TEST(Channel, EdcaGivesTheBusySlotOnlyToACounterThatRanWhenTheMediumTurnedBusy) {
  mac::DcfConfig cfg;
  cfg.counting = mac::SlotCounting::edca;
  cfg.cw = 1023;
  const Duration aifs = cfg.sifs + cfg.slot * 2;
  struct F {};
  // Find a seed whose first two draws are >= 3 (the initial backoff and the next one).
  for (std::uint64_t seed = 1; seed < 100; ++seed) {
    mac::DcfMac<F> probe(cfg, seed, 0);
    const std::uint32_t first = probe.backoff_slots();
    probe.tx_done(Time{}, 0);
    if (first < 3 || probe.last_draw() < 3) continue;
    // A: the initial backoff counts from AIFS; the medium turns busy one idle slot later,
    // while it still counts (first >= 3).
    {
      mac::DcfMac<F> m(cfg, seed, 0);
      const Time busy_at = Time{} + aifs + cfg.slot;  // one idle slot counted
      m.busy(busy_at, busy_at + Duration::nanoseconds(100'000));
      F f;
      ASSERT_TRUE(m.enqueue(f, busy_at, 0));
      const Time idle = busy_at + Duration::nanoseconds(100'000);
      // Remaining first - 1 slots, minus the busy slot, after AIFS.
      EXPECT_EQ(*m.next_access(), idle + cfg.sifs + cfg.slot * 2 + cfg.slot * static_cast<std::int64_t>(first - 2));
    }
    // B: the same, but the counter is drawn during the busy period (post-backoff of a
    // transmission that ends inside it): no extra slot.
    {
      mac::DcfMac<F> m(cfg, seed, 0);
      const Time busy_at = Time::from_ns(50'000'000);  // the initial backoff has long run out
      m.busy(busy_at, busy_at + Duration::nanoseconds(100'000));
      m.tx_done(busy_at + Duration::nanoseconds(10'000), 0);  // draws the second backoff
      const std::uint32_t drawn = m.backoff_slots();
      ASSERT_EQ(drawn, m.last_draw());
      F f;
      ASSERT_TRUE(m.enqueue(f, busy_at + Duration::nanoseconds(20'000), 1));
      const Time idle = busy_at + Duration::nanoseconds(100'000);
      EXPECT_EQ(*m.next_access(), idle + cfg.sifs + cfg.slot * 2 + cfg.slot * static_cast<std::int64_t>(drawn));
    }
    return;
  }
  FAIL() << "no seed with two draws >= 3";
}

// A frame's queue lifetime (ns-3's WifiMacQueue MaxDelay): frames queued more than
// max_delay ago are discarded when access is granted, the first fresh one goes; if none is
// left, nothing goes and a keyed backoff is drawn; a full queue discards its expired
// frames before it refuses one.
TEST(Channel, AFrameQueuedLongerThanItsLifetimeIsDiscardedAtTheNextAccess) {
  mac::DcfConfig cfg;
  cfg.max_delay = Duration::nanoseconds(1'000'000);  // 1 ms
  struct F {
    int id = 0;
  };
  const std::uint64_t seed = 3;
  const Time t0 = Time::from_ns(10'000'000);  // the initial backoff has long run out
  std::vector<int> expired;
  auto note = [&](F&& f) { expired.push_back(f.id); };
  {  // A waits out a 2 ms busy medium and expires; B, queued 1.5 ms later, goes.
    mac::DcfMac<F> m(cfg, seed, 0);
    m.busy(t0, t0 + Duration::nanoseconds(2'000'000));
    F a{1}, b{2};
    ASSERT_TRUE(m.enqueue(a, t0, 10, note));
    ASSERT_TRUE(m.enqueue(b, t0 + Duration::nanoseconds(1'500'000), 11, note));
    const Time at = *m.next_access();
    ASSERT_GT(at, t0 + cfg.max_delay);
    std::optional<F> got = m.take(at, note);
    ASSERT_TRUE(got);
    EXPECT_EQ(got->id, 2);
    EXPECT_EQ(expired, std::vector<int>{1});
    EXPECT_EQ(m.queued(), 0u);
  }
  expired.clear();
  {  // Only A, expired: nothing goes, and the backoff is the keyed release draw at A's key.
    mac::DcfMac<F> m(cfg, seed, 0);
    m.busy(t0, t0 + Duration::nanoseconds(2'000'000));
    F a{1};
    ASSERT_TRUE(m.enqueue(a, t0, 10, note));
    const Time at = *m.next_access();
    EXPECT_FALSE(m.take(at, note));
    EXPECT_EQ(expired, std::vector<int>{1});
    EXPECT_FALSE(m.next_access());
    EXPECT_EQ(m.backoff_slots(), RngStream(seed, stream_key("mac.backoff.release", 0)).at(10) % (cfg.cw + 1));
  }
  expired.clear();
  {  // 1 ns short of max_delay it goes; exactly max_delay old it has expired (ns-3's
     // WifiMacQueueContainer wipes an MPDU whose expiryTime <= now).
    mac::DcfMac<F> m(cfg, seed, 0);
    F a{1};
    ASSERT_TRUE(m.enqueue(a, t0, 10, note));
    std::optional<F> got = m.take(t0 + cfg.max_delay - Duration::nanoseconds(1), note);
    ASSERT_TRUE(got);
    EXPECT_TRUE(expired.empty());
    mac::DcfMac<F> m2(cfg, seed, 0);
    F b{2};
    ASSERT_TRUE(m2.enqueue(b, t0, 10, note));
    EXPECT_FALSE(m2.take(t0 + cfg.max_delay, note));
    EXPECT_EQ(expired, std::vector<int>{2});
    expired.clear();
  }
  {  // A full queue (limit 1) refuses B while A is fresh, and takes C once A has expired.
    mac::DcfConfig c1 = cfg;
    c1.queue_limit = 1;
    mac::DcfMac<F> m(c1, seed, 0);
    m.busy(t0, t0 + Duration::nanoseconds(5'000'000));
    F a{1}, b{2}, c{3};
    ASSERT_TRUE(m.enqueue(a, t0, 10, note));
    EXPECT_FALSE(m.enqueue(b, t0 + Duration::nanoseconds(500'000), 11, note));
    EXPECT_TRUE(expired.empty());
    EXPECT_TRUE(m.enqueue(c, t0 + Duration::nanoseconds(1'500'000), 12, note));
    EXPECT_EQ(expired, std::vector<int>{1});
    EXPECT_EQ(m.queued(), 1u);
  }
  expired.clear();
  {  // max_delay 0: no lifetime at all.
    mac::DcfConfig c0 = cfg;
    c0.max_delay = Duration{};
    mac::DcfMac<F> m(c0, seed, 0);
    m.busy(t0, t0 + Duration::nanoseconds(2'000'000'000));
    F a{1};
    ASSERT_TRUE(m.enqueue(a, t0, 10, note));
    std::optional<F> got = m.take(*m.next_access(), note);
    ASSERT_TRUE(got);
    EXPECT_TRUE(expired.empty());
  }
}

// On the channel, every candidate of a discarded frame gets mac_queue_expired, and the
// radio counts the frame; a saturated cluster with the default lifetime discards, one
// without a lifetime does not.
TEST(Channel, ASaturatedDcfDiscardsFramesPastTheirLifetimeWithTheirOwnFate) {
  for (const bool lifetime : {true, false}) {
    RadioConfig r = dcf(15, true, mac::AccessRule::ns3);
    r.dcf.queue_limit = 500;
    r.dcf.max_delay = lifetime ? Duration::nanoseconds(500'000'000) : Duration{};
    const int n = 5;
    Cluster c(n, r, 2);
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < 400; ++k) c.medium->broadcast(i, c.payload(1000), {});
    c.sim.run();
    const auto& fate = c.medium->stats().fate;
    const auto& st = c.medium->radio()->stats();
    const std::uint64_t exp = fate[static_cast<std::size_t>(Fate::mac_queue_expired)];
    EXPECT_EQ(exp, st.mac_queue_expired * (n - 1)) << lifetime;
    EXPECT_EQ(st.frames + st.mac_queue_expired + st.mac_queue_full, static_cast<std::uint64_t>(n * 400)) << lifetime;
    if (lifetime) {
      // 2000 frames of 1000 bytes, >= 1.3 ms each at 6 Mb/s: even 5 at once need 0.5 s.
      EXPECT_GT(st.mac_queue_expired, 0u);
    } else {
      EXPECT_EQ(st.mac_queue_expired, 0u);
      EXPECT_EQ(st.frames, static_cast<std::uint64_t>(n * 400));
    }
  }
}

// Configurations the channel cannot run are refused when it is built or grown.
TEST(Channel, APreambleWindowLongerThanTheShortestFrameAndALateTdmaNodeAreRefused) {
  RadioConfig r = dcf(15, true, mac::AccessRule::ns3);
  r.phy.preamble_detection_duration = Duration::nanoseconds(1'000'000);
  EXPECT_THROW(Cluster(2, r), std::invalid_argument);

  RadioConfig t;
  t.mac = MacKind::tdma;
  Cluster c(3, t);
  c.medium->broadcast(0, c.payload(50), {});  // lays out the TDMA frame for 3 nodes
  Count late;
  EXPECT_THROW(c.medium->add_node({0, 0}, late), std::logic_error);
}

namespace {
// Keys by (src, kind, cycle, iteration), as a recorded log gives them (replay).
struct KeyOracle final : FateOracle {
  std::map<std::tuple<NodeId, std::uint32_t, std::uint32_t, std::uint32_t>, std::uint64_t> keys;
  std::optional<RecordedFate> do_lookup(NodeId, NodeId, MessageMeta) const override { return std::nullopt; }
  std::optional<std::uint64_t> do_recorded_key(NodeId src, MessageMeta m) const override {
    const auto it = keys.find({src, m.kind, m.cycle, m.iteration});
    return it == keys.end() ? std::nullopt : std::optional(it->second);
  }
};

// A faded link, no contention: node 0 sends one message every 10 ms to node 1, 40 m away,
// with Rayleigh fading (about a third are lost below the -82 dBm preamble threshold) and
// 2 ms of send jitter. Returns, per message (by its iteration), the delivery delay or -1.
std::map<std::uint32_t, std::int64_t> faded_link(int extra_first, const FateOracle* oracle) {
  RadioConfig r = dcf(15, true, mac::AccessRule::always_backoff);
  r.phy.rule = phy::DecisionRule::error_model;
  r.fading = FadingKind::rayleigh;
  r.send_jitter = Duration::nanoseconds(2'000'000);
  Simulation sim;
  NullSink trace;
  MediumConfig mc;
  mc.range.range = 100;
  mc.seed = 11;
  mc.radio = r;
  Medium m(sim, mc, trace);
  if (oracle) m.set_oracle(oracle);
  struct Log final : Receiver {
    std::map<std::uint32_t, std::int64_t> delay;
    Simulation* sim;
    void on_receive(const Delivery& d) override {
      if (d.meta.kind == 1) delay[d.meta.iteration] = (sim->now() - d.t_sent).ns();
    }
  } log;
  log.sim = &sim;
  Count quiet;
  m.add_node({0, 0}, quiet);
  m.add_node({40, 0}, log);
  const Bytes b = std::make_shared<const std::string>(100, 'x');
  int k = 0;
  for (int e = 0; e < extra_first; ++e, ++k)  // messages the other run never sent (kind 2)
    sim.schedule_at(Time::from_ns(10'000'000LL * (k + 1)), [&m, b, e] { m.broadcast(0, b, MessageMeta{2, 0, static_cast<std::uint32_t>(e)}); });
  for (std::uint32_t i = 0; i < 200; ++i, ++k)
    sim.schedule_at(Time::from_ns(10'000'000LL * (k + 1)), [&m, b, i] { m.broadcast(0, b, MessageMeta{1, 0, i}); });
  sim.run();
  std::map<std::uint32_t, std::int64_t> out;
  for (std::uint32_t i = 0; i < 200; ++i) out[i] = log.delay.contains(i) ? log.delay[i] : -1;
  return out;
}
}  // namespace

// Replay on a radio channel: a broadcast given its recorded key draws the recorded send
// jitter, backoff, fading and reception uniform. Run B sends 37 messages that run A never
// sent before the 200 they share, which shifts B's message counter: without the keys B's
// shared messages meet other draws; with A's keys imposed, exactly A's.
TEST(Channel, ABroadcastGivenItsRecordedKeyDrawsTheRecordedJitterBackoffAndFading) {
  const auto a = faded_link(0, nullptr);
  std::size_t lost = 0;
  for (const auto& [i, d] : a) lost += d < 0;
  ASSERT_GT(lost, 20u);
  ASSERT_LT(lost, 180u);
  const auto shifted = faded_link(37, nullptr);
  std::size_t differ = 0;
  for (const auto& [i, d] : a) differ += shifted.at(i) != d;
  EXPECT_GT(differ, 100u) << "another counter, other draws";
  KeyOracle keys;
  for (std::uint32_t i = 0; i < 200; ++i) keys.keys[{0, 1, 0, i}] = i;  // A's counter: message i was A's i-th
  EXPECT_EQ(faded_link(37, &keys), a);
}

namespace {
struct SaturatedRun {
  std::uint64_t delivered = 0, decided = 0, frames = 0;
  double delivery() const { return static_cast<double>(delivered) / static_cast<double>(decided); }
};
SaturatedRun saturated(int n, std::uint32_t cw, bool eifs, phy::DecisionRule rule, std::uint64_t seed) {
  RadioConfig r = dcf(cw, eifs, mac::AccessRule::ns3, mac::SlotCounting::edca);
  r.phy.rule = rule;
  Cluster c(n, r, seed);
  const int frames = 400'000 / n + 500;
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < frames; ++k) c.medium->broadcast(i, c.payload(100), {});
  c.sim.run_until(Time::from_ns(static_cast<std::int64_t>(frames * 0.5 * 250e3)));
  SaturatedRun s;
  for (auto v : c.medium->stats().fate) s.decided += v;
  s.delivered = c.medium->stats().fate[0];
  s.frames = c.medium->radio()->stats().frames;
  return s;
}
}  // namespace

// EIFS in the saturated broadcast (docs/CHANNEL_VALIDATION.md, "EIFS"). A station arms
// EIFS only after a frame it locked onto whose payload then failed (ns-3's
// NotifyRxEndError; phy/reception.hpp); a frame that fails its header (the error model's
// SIGNAL check) or that it never locked onto arms nothing. With ns-3's error model the
// equal-power frames of the cluster that overlap fail at the header, so EIFS is never
// armed and turning it on changes nothing, frame for frame. The SINR-threshold rule of the
// Bianchi comparison judges only the whole frame at its end: every station that locked
// onto a collided frame (all but the colliding senders, which were transmitting) arms
// EIFS and waits EIFS - DIFS = 60 us (6.7 slots) longer than the colliding senders, which
// wait DIFS; the run differs (the figures it prints are in the document).
TEST(Channel, EifsChangesNothingWhenOverlapsFailTheirHeaderAndSomethingWhenTheyFailTheirPayload) {
  for (int n : {5, 10, 20}) {
    const SaturatedRun eoff = saturated(n, 15, false, phy::DecisionRule::error_model, 1);
    const SaturatedRun eon = saturated(n, 15, true, phy::DecisionRule::error_model, 1);
    EXPECT_EQ(eon.delivered, eoff.delivered) << n;
    EXPECT_EQ(eon.frames, eoff.frames) << n;
    const SaturatedRun off = saturated(n, 15, false, phy::DecisionRule::sinr_threshold, 1);
    const SaturatedRun on = saturated(n, 15, true, phy::DecisionRule::sinr_threshold, 1);
    EXPECT_GT(on.delivered, off.delivered) << n << ": the colliding senders' head start staggers contention";
    EXPECT_LT(on.frames, off.frames) << n << ": the EIFS waits cost airtime";
    const double tau = 2.0 / (15 + 2.0);
    std::printf("n %d cw 15: Bianchi %.4f; sinr_threshold delivery %.4f EIFS off, %.4f on (%+.1f %%), frames %llu off, %llu on; "
                "error_model %.4f (EIFS on and off)\n",
                n, std::pow(1 - tau, n - 1), off.delivery(), on.delivery(), 100 * (on.delivery() / off.delivery() - 1),
                static_cast<unsigned long long>(off.frames), static_cast<unsigned long long>(on.frames), eoff.delivery());
  }
}
