// Tests of the deterministic engine (core/).
#include <gtest/gtest.h>

#include <cmath>
#include <iomanip>
#include <set>
#include <tuple>
#include <variant>
#include <stdexcept>
#include <string>
#include <vector>

#include "dmpc/core/event.hpp"
#include "dmpc/core/mailbox.hpp"
#include "dmpc/core/rng.hpp"
#include "dmpc/core/simulation.hpp"
#include "dmpc/core/trace.hpp"
#include "dmpc/core/trace_kinds.hpp"

using namespace dmpc;
using namespace dmpc::literals;

// ---- time ------------------------------------------------------------------------------

TEST(Time, FromSecondsRoundsToTheNearestNanosecond) {
  // 0.1 s is not representable in binary; it must still map to exactly 100'000'000 ns.
  EXPECT_EQ(Duration::from_seconds(0.1).ns(), 100'000'000);
  EXPECT_EQ(Duration::from_seconds(1e-9 * 0.6).ns(), 1);
  EXPECT_EQ((Time{} + 5_ms - Time{}).ns(), 5'000'000);
  EXPECT_THROW(Duration::from_seconds(std::nan("")), std::out_of_range);
  static_assert(!std::is_convertible_v<double, Duration>, "no implicit conversion from double");
  static_assert(!std::is_convertible_v<double, Time>);
}

// ---- event queue -----------------------------------------------------------------------

TEST(EventQueue, EqualTimesPopInInsertionOrder) {
  // Expectation: ten events at the same time run in the order they were scheduled,
  // interleaved with earlier/later events by time only.
  Simulation sim;
  std::vector<int> order;
  for (int i = 0; i < 10; ++i) sim.schedule_at(Time::from_ns(100), [&order, i] { order.push_back(i); });
  sim.schedule_at(Time::from_ns(50), [&order] { order.push_back(-1); });
  sim.schedule_at(Time::from_ns(200), [&order] { order.push_back(99); });
  sim.run();
  EXPECT_EQ(order, (std::vector<int>{-1, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 99}));
  EXPECT_EQ(sim.now().ns(), 200);
}

TEST(EventQueue, CancelledEventsNeverRunAndOthersKeepTheirOrder) {
  Simulation sim;
  std::vector<int> order;
  std::vector<EventId> ids;
  for (int i = 0; i < 6; ++i) ids.push_back(sim.schedule_at(Time::from_ns(10 * (i % 3)), [&order, i] { order.push_back(i); }));
  EXPECT_TRUE(sim.cancel(ids[1]));
  EXPECT_FALSE(sim.cancel(ids[1])) << "second cancel reports false";
  EXPECT_TRUE(sim.cancel(ids[3]));
  sim.run();
  // times: 0:0 1:10 2:20 3:0 4:10 5:20 ; cancelled 1 and 3
  EXPECT_EQ(order, (std::vector<int>{0, 4, 2, 5}));
}

TEST(EventQueue, RandomScheduleIsPoppedSortedByTimeThenSeq) {
  // Expectation: for 20000 random keys, pop order equals a stable sort by time.
  EventQueue q;
  RngStream rng(7, stream_key("test.queue"));
  std::vector<std::pair<std::int64_t, std::uint64_t>> keys;
  for (int i = 0; i < 20000; ++i) {
    const auto t = static_cast<std::int64_t>(rng.next_u64() % 500);
    keys.emplace_back(t, q.push(Time::from_ns(t), Action{}).seq);
  }
  std::stable_sort(keys.begin(), keys.end(), [](auto& a, auto& b) { return a.first < b.first; });
  for (auto& k : keys) {
    ASSERT_FALSE(q.empty());
    auto e = q.pop();
    ASSERT_EQ(e.t, k.first);
    ASSERT_EQ(e.seq, k.second);
  }
  EXPECT_TRUE(q.empty());
}

TEST(Simulation, SchedulingInThePastIsRejected) {
  Simulation sim;
  sim.run_until(Time::from_ns(1000));
  EXPECT_THROW(sim.schedule_at(Time::from_ns(999), [] {}), std::invalid_argument);
}

// ---- processes, sleep, timeouts --------------------------------------------------------

TEST(Process, SpawnedProcessTakesItsFirstStepThroughTheQueue) {
  // Expectation: spawn() does not run the body inline; an event scheduled before the spawn
  // at the same time runs first.
  Simulation sim;
  std::vector<std::string> log;
  sim.schedule_at(Time{}, [&] { log.push_back("event"); });
  sim.spawn([](std::vector<std::string>& l) -> Task<void> {
    l.push_back("process");
    co_return;
  }(log), "p");
  EXPECT_TRUE(log.empty());
  sim.run();
  EXPECT_EQ(log, (std::vector<std::string>{"event", "process"}));
  EXPECT_EQ(sim.live_processes(), 0u);
}

TEST(Process, SleepForAdvancesVirtualTimeExactly) {
  Simulation sim;
  std::vector<std::int64_t> seen;
  sim.spawn([](Simulation& s, std::vector<std::int64_t>& v) -> Task<void> {
    co_await s.sleep_for(3_ms);
    v.push_back(s.now().ns());
    co_await s.sleep_until(Time::from_ns(10'000'000));
    v.push_back(s.now().ns());
    co_await s.sleep_until(Time::from_ns(1));  // in the past: yields at now
    v.push_back(s.now().ns());
  }(sim, seen), "sleeper");
  sim.run();
  EXPECT_EQ(seen, (std::vector<std::int64_t>{3'000'000, 10'000'000, 10'000'000}));
}

static Task<int> add_later(Simulation& sim, int a, int b) {
  co_await sim.sleep_for(1_us);
  co_return a + b;
}

TEST(Task, NestedTasksReturnValuesAndAreLazy) {
  Simulation sim;
  int result = 0;
  bool started = false;
  auto lazy = [](bool& s) -> Task<int> {
    s = true;
    co_return 1;
  }(started);
  EXPECT_FALSE(started) << "a Task does not start until awaited";
  sim.spawn([](Simulation& s, int& r, Task<int> t) -> Task<void> {
    r = co_await add_later(s, 2, 3) + co_await std::move(t);
  }(sim, result, std::move(lazy)), "adder");
  sim.run();
  EXPECT_TRUE(started);
  EXPECT_EQ(result, 6);
  EXPECT_EQ(sim.now().ns(), 1000);
}

TEST(Mailbox, ReceiveWithTimeoutReturnsTheMessageOrTimedOut) {
  // Expectation: the first receive (timeout 5 ms) gets the message sent at 2 ms; the second
  // (timeout 5 ms, nothing sent) times out at 2 + 5 = 7 ms; a message sent at 20 ms is
  // queued and taken at once by a receive at 25 ms.
  Simulation sim;
  Mailbox<int> box(sim);
  std::vector<std::string> log;
  sim.spawn([](Simulation& s, Mailbox<int>& b, std::vector<std::string>& l) -> Task<void> {
    auto r1 = co_await b.receive(5_ms);
    l.push_back(std::string(to_string(r1.status)) + "@" + std::to_string(s.now().ns() / 1'000'000) + "=" + std::to_string(r1 ? *r1 : -1));
    auto r2 = co_await b.receive(5_ms);
    l.push_back(std::string(to_string(r2.status)) + "@" + std::to_string(s.now().ns() / 1'000'000));
    co_await s.sleep_until(Time::from_ns(25'000'000));
    auto r3 = co_await b.receive(1_ms);
    l.push_back(std::string(to_string(r3.status)) + "@" + std::to_string(s.now().ns() / 1'000'000) + "=" + std::to_string(r3 ? *r3 : -1));
  }(sim, box, log), "rx");
  sim.schedule_at(Time::from_ns(2'000'000), [&] { box.send(42); });
  sim.schedule_at(Time::from_ns(20'000'000), [&] { box.send(7); });
  sim.run();
  EXPECT_EQ(log, (std::vector<std::string>{"done@2=42", "timed_out@7", "done@25=7"}));
}

static std::vector<int> two_receives(std::int64_t send_at_ns) {
  Simulation sim;
  Mailbox<int> box(sim);
  std::vector<int> got;
  sim.spawn([](Simulation& s, Mailbox<int>& b, std::vector<int>& g) -> Task<void> {
    auto r = co_await b.receive(1_ms);  // the timer is armed at t = 0, after the send below
    g.push_back(r ? *r : -1);
    co_await s.sleep_for(10_ms);
    auto r2 = co_await b.receive(1_ms);
    g.push_back(r2 ? *r2 : -1);
  }(sim, box, got), "rx");
  sim.schedule_at(Time::from_ns(send_at_ns), [&] { box.send(5); });
  sim.run();
  return got;
}

TEST(Mailbox, MessageArrivingAfterATimeoutIsKeptForTheNextReceive) {
  // Expectation: a message sent 1 ns after the 1 ms timeout is not lost: the next receive
  // takes it.
  EXPECT_EQ(two_receives(1'000'001), (std::vector<int>{-1, 5}));
}

TEST(Mailbox, MessageAndTimeoutAtTheSameInstantAreOrderedBySeq) {
  // Expectation: the send is scheduled (seq 2) before the receive arms its timer (seq 3),
  // so at t = 1 ms the send runs first and the receive gets the message; the later
  // receive times out. Ties are decided by insertion order, never by chance.
  EXPECT_EQ(two_receives(1'000'000), (std::vector<int>{5, -1}));
}

TEST(Ops, AnyOfReturnsTheFirstToCompleteAndLeavesTheOthersPending) {
  Simulation sim;
  Event<int> ev(sim);
  std::size_t which = 99;
  OpState timer_state = OpState::cancelled;
  sim.spawn([](Simulation& s, Event<int>& e, std::size_t& w, OpState& ts) -> Task<void> {
    auto wait = e.wait();
    auto t = timeout(s, 10_ms);
    w = co_await any_of(wait, t);
    ts = t.state();
  }(sim, ev, which, timer_state), "any");
  sim.schedule_at(Time::from_ns(3'000'000), [&] { ev.trigger(11); });
  sim.run();
  EXPECT_EQ(which, 0u);
  EXPECT_EQ(timer_state, OpState::pending) << "any_of does not cancel the loser";
  EXPECT_EQ(sim.now().ns(), 3'000'000) << "the disarmed timer left no event behind";
}

TEST(Ops, AllOfWaitsForEveryOp) {
  Simulation sim;
  Event<int> a(sim), b(sim);
  std::int64_t t_done = -1;
  int sum = 0;
  sim.spawn([](Simulation& s, Event<int>& x, Event<int>& y, std::int64_t& t, int& sm) -> Task<void> {
    auto wx = x.wait();
    auto wy = y.wait();
    co_await all_of(wx, wy);
    t = s.now().ns();
    sm = wx.value() + wy.value();
  }(sim, a, b, t_done, sum), "all");
  sim.schedule_at(Time::from_ns(5), [&] { b.trigger(2); });
  sim.schedule_at(Time::from_ns(9), [&] { a.trigger(40); });
  sim.run();
  EXPECT_EQ(t_done, 9);
  EXPECT_EQ(sum, 42);
}

TEST(Ops, WithTimeoutMarksTheOpTimedOut) {
  Simulation sim;
  Event<int> ev(sim);
  OpState st = OpState::pending;
  std::int64_t t = 0;
  sim.spawn([](Simulation& s, Event<int>& e, OpState& out, std::int64_t& when) -> Task<void> {
    auto w = e.wait();
    out = co_await with_timeout(w, 4_ms);
    when = s.now().ns();
  }(sim, ev, st, t), "wt");
  sim.schedule_at(Time::from_ns(9'000'000), [&] { ev.trigger(1); });  // too late
  sim.run();
  EXPECT_EQ(st, OpState::timed_out);
  EXPECT_EQ(t, 4'000'000);
}

TEST(Ops, CancelledOpReportsCancelled) {
  Simulation sim;
  Mailbox<int> box(sim);
  auto r = box.receive();
  r.cancel();
  EXPECT_EQ(r.state(), OpState::cancelled);
  box.send(1);
  EXPECT_EQ(box.size(), 1u) << "a cancelled receive takes nothing";
}

TEST(Ops, EventTriggeredTwiceThrows) {
  Simulation sim;
  Event<int> ev(sim);
  ev.trigger(1);
  EXPECT_THROW(ev.trigger(2), std::logic_error);
}

// ---- exceptions ------------------------------------------------------------------------

TEST(Process, ExceptionEscapingAProcessComesOutOfRunNamingIt) {
  Simulation sim;
  sim.spawn([](Simulation& s) -> Task<void> {
    co_await s.sleep_for(1_ms);
    co_await [](Simulation& s2) -> Task<void> {
      co_await s2.sleep_for(1_ms);
      throw std::runtime_error("solver exploded");
    }(s);
  }(sim), "robot 3");
  try {
    sim.run();
    FAIL() << "run() should have thrown";
  } catch (const ProcessFailure& e) {
    EXPECT_EQ(e.process_name(), "robot 3");
    EXPECT_NE(std::string(e.what()).find("robot 3"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("solver exploded"), std::string::npos);
    EXPECT_THROW(std::rethrow_exception(e.cause()), std::runtime_error);
  }
  EXPECT_EQ(sim.now().ns(), 2'000'000);
}

TEST(Task, ExceptionIsRethrownAtTheAwaitSite) {
  Simulation sim;
  std::string caught;
  sim.spawn([](std::string& c) -> Task<void> {
    try {
      co_await []() -> Task<int> {
        throw std::invalid_argument("bad");
        co_return 0;
      }();
    } catch (const std::invalid_argument& e) {
      c = e.what();
    }
  }(caught), "catcher");
  sim.run();
  EXPECT_EQ(caught, "bad");
}

// ---- ownership -------------------------------------------------------------------------

struct Counted {
  static inline int alive = 0;
  Counted() { ++alive; }
  Counted(const Counted&) { ++alive; }
  ~Counted() { --alive; }
};

TEST(Simulation, TeardownDestroysEveryPendingCoroutineFrame) {
  // Expectation: processes suspended on sleeps, mailboxes (also one whose mailbox dies
  // first) and nested tasks are all destroyed with the Simulation; locals' destructors run.
  // Under ASan this test also proves there is no leak or use-after-free.
  Counted::alive = 0;
  {
    Simulation sim;
    Mailbox<int> box(sim);
    auto early_box = std::make_unique<Mailbox<int>>(sim);
    for (int i = 0; i < 3; ++i)
      sim.spawn([](Simulation& s, Mailbox<int>& b) -> Task<void> {
        Counted c;
        co_await [](Simulation& s2, Mailbox<int>& b2) -> Task<void> {
          Counted inner;
          auto r = co_await b2.receive(1000_s);
          (void)r;
          co_await s2.sleep_for(1_s);
        }(s, b);
      }(sim, box), "waiter " + std::to_string(i));
    sim.spawn([](Simulation& s) -> Task<void> {
      Counted c;
      co_await s.sleep_for(1000_s);
    }(sim), "sleeper");
    sim.spawn([](Mailbox<int>& b) -> Task<void> {
      Counted c;
      auto r = b.receive();
      co_await r;
    }(*early_box), "early");
    sim.run_until(Time::from_ns(1'000'000));
    EXPECT_EQ(Counted::alive, 3 * 2 + 1 + 1);
    EXPECT_EQ(sim.live_processes(), 5u);
    early_box.reset();  // a mailbox destroyed while a process waits on it
  }
  EXPECT_EQ(Counted::alive, 0);
}

TEST(Simulation, TwoSimulationsInOneProcessAreIndependent) {
  Simulation a, b;
  std::vector<std::string> log;
  a.spawn([](Simulation& s, std::vector<std::string>& l) -> Task<void> {
    co_await s.sleep_for(5_ms);
    l.push_back("a@" + std::to_string(s.now().ns()));
  }(a, log), "pa");
  b.spawn([](Simulation& s, std::vector<std::string>& l) -> Task<void> {
    co_await s.sleep_for(1_ms);
    l.push_back("b@" + std::to_string(s.now().ns()));
  }(b, log), "pb");
  a.run();
  EXPECT_EQ(b.now().ns(), 0) << "running a does not advance b";
  b.run();
  EXPECT_EQ(log, (std::vector<std::string>{"a@5000000", "b@1000000"}));
}

TEST(Simulation, RunUntilStopsAtTheHorizonAndResumesLater) {
  Simulation sim;
  int ticks = 0;
  sim.spawn([](Simulation& s, int& t) -> Task<void> {
    for (;;) {
      co_await s.sleep_for(10_ms);
      ++t;
    }
  }(sim, ticks), "ticker");
  sim.run_until(Time::from_ns(35'000'000));
  EXPECT_EQ(ticks, 3);
  EXPECT_EQ(sim.now().ns(), 35'000'000);
  sim.run_until(Time::from_ns(100'000'000));
  EXPECT_EQ(ticks, 10);
}

// ---- RNG -------------------------------------------------------------------------------

TEST(Rng, SameSeedAndKeyGiveTheSameSequence) {
  RngStream a(123, stream_key("loss", 1, 2)), b(123, stream_key("loss", 1, 2));
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(a.next_u64(), b.next_u64());
  RngStream c(124, stream_key("loss", 1, 2));
  RngStream d(123, stream_key("loss", 2, 1));
  EXPECT_NE(RngStream(123, stream_key("loss", 1, 2)).next_u64(), c.next_u64());
  EXPECT_NE(RngStream(123, stream_key("loss", 1, 2)).next_u64(), d.next_u64());
}

TEST(Rng, AddingDrawsToStreamALeavesStreamBUnchanged) {
  // Two runs: in the second, stream A is drawn 5000 extra times, interleaved with B.
  // Expectation: B's sequence is identical in both runs.
  std::vector<std::uint64_t> b1, b2;
  {
    RngStream a(9, stream_key("A")), b(9, stream_key("B"));
    for (int i = 0; i < 1000; ++i) {
      (void)a.next_u64();
      b1.push_back(b.next_u64());
    }
  }
  {
    RngStream a(9, stream_key("A")), b(9, stream_key("B"));
    for (int i = 0; i < 1000; ++i) {
      for (int k = 0; k < 5; ++k) (void)a.normal(0, 1);
      b2.push_back(b.next_u64());
    }
  }
  EXPECT_EQ(b1, b2);
  RngStream s(9, stream_key("B"));
  EXPECT_EQ(s.at(500), b1[500]) << "a draw is a function of its counter alone";
}

TEST(Rng, KnownValuesArePinnedAcrossPlatforms) {
  // SplitMix64 mixing is pure integer arithmetic: these values must never change, on any
  // compiler or standard library. (If they do, every golden fingerprint changes too.)
  EXPECT_EQ(mix64(0), 0u);
  EXPECT_EQ(mix64(1), 0x5692161d100b05e5ULL);
  RngStream s(1, stream_key("pin"));
  const std::uint64_t first = s.next_u64();
  EXPECT_EQ(first, RngStream(1, stream_key("pin")).at(0));
}

// Moments of n i.i.d. draws: the sample mean has sd sigma/sqrt(n); we accept 5 sd (a
// two-sided probability of 5.7e-7 for a correct generator, and the seed is fixed, so the
// test is deterministic). The sample variance of n draws has sd ~ sigma^2 sqrt((k-1)/n),
// with k the kurtosis (3 normal, 9 exponential, 1.8 uniform).
static void moments(const std::vector<double>& x, double& mean, double& var) {
  double m = 0;
  for (double v : x) m += v;
  m /= static_cast<double>(x.size());
  double s = 0;
  for (double v : x) s += (v - m) * (v - m);
  mean = m;
  var = s / static_cast<double>(x.size() - 1);
}

TEST(Rng, DistributionMomentsLieWithinDerivedBounds) {
  const int n = 200000;
  const double sn = std::sqrt(static_cast<double>(n));
  double m, v;
  std::vector<double> x(n);
  RngStream u(2024, stream_key("moments.uniform"));
  for (auto& e : x) e = u.uniform(2.0, 4.0);  // mean 3, var 1/3
  moments(x, m, v);
  EXPECT_NEAR(m, 3.0, 5 * std::sqrt(1.0 / 3) / sn);
  EXPECT_NEAR(v, 1.0 / 3, 5 * (1.0 / 3) * std::sqrt(0.8 / n));

  RngStream g(2024, stream_key("moments.normal"));
  for (auto& e : x) e = g.normal(-1.0, 2.0);  // mean -1, var 4
  moments(x, m, v);
  EXPECT_NEAR(m, -1.0, 5 * 2.0 / sn);
  EXPECT_NEAR(v, 4.0, 5 * 4.0 * std::sqrt(2.0 / n));

  RngStream ex(2024, stream_key("moments.exp"));
  for (auto& e : x) e = ex.exponential(0.5);  // mean 0.5, var 0.25
  moments(x, m, v);
  EXPECT_NEAR(m, 0.5, 5 * 0.5 / sn);
  EXPECT_NEAR(v, 0.25, 5 * 0.25 * std::sqrt(8.0 / n));

  // Bernoulli(0.1): mean 0.1, sd sqrt(0.09/n).
  RngStream be(2024, stream_key("moments.bern"));
  int hits = 0;
  for (int i = 0; i < n; ++i) hits += be.bernoulli(0.1);
  EXPECT_NEAR(hits / double(n), 0.1, 5 * std::sqrt(0.09 / n));

  // Geometric(0.2) on {1,2,...}: mean 1/p = 5, var (1-p)/p^2 = 20.
  RngStream ge(2024, stream_key("moments.geom"));
  for (auto& e : x) e = static_cast<double>(ge.geometric(0.2));
  moments(x, m, v);
  EXPECT_NEAR(m, 5.0, 5 * std::sqrt(20.0) / sn);
  double mn = 1e9;
  for (double e : x) mn = std::min(mn, e);
  EXPECT_EQ(mn, 1.0) << "support starts at 1";

  // Truncated normal on [0, 1] of N(0.5, 1): symmetric, so mean 0.5; all inside.
  RngStream tn(2024, stream_key("moments.tn"));
  for (auto& e : x) {
    e = tn.truncated_normal(0.5, 1.0, 0.0, 1.0);
    ASSERT_GE(e, 0.0);
    ASSERT_LE(e, 1.0);
  }
  moments(x, m, v);
  EXPECT_NEAR(m, 0.5, 5 * std::sqrt(1.0 / 12) / sn);  // var <= uniform's 1/12
}

// ---- trace -----------------------------------------------------------------------------

TEST(Trace, FingerprintDependsOnOrderAndRoundsFloats) {
  auto fp = [](std::vector<TraceRecord> rs) {
    FingerprintSink s;
    for (auto& r : rs) s.record(r);
    return s.value();
  };
  TraceRecord r1{Time::from_ns(1), "a", 0, 1, 0, 0, 0, 0, "delivered", {0.5, 0, 0, 0, 0, 0}, 1};
  TraceRecord r2{Time::from_ns(2), "b", 1, 0, 0, 0, 0, 0, "random_loss", {}, 0};
  TraceRecord r1b = r1;
  r1b.v[0] = 0.5 + 1e-13;  // below the 1e-9 quantum
  TraceRecord r1c = r1;
  r1c.v[0] = 0.5 + 1e-6;
  EXPECT_EQ(fp({r1, r2}), fp({r1b, r2}));
  EXPECT_NE(fp({r1, r2}), fp({r2, r1}));
  EXPECT_NE(fp({r1, r2}), fp({r1c, r2}));
  MemorySink m;
  m.record(r1);
  m.record(r2);
  EXPECT_EQ(m.count("a"), 1u);
  EXPECT_EQ(m.count("b", "random_loss"), 1u);
}

TEST(Trace, SameTextComparesEveryByteAtEveryLength) {
  // Texts of 0 to 24 bytes, at two addresses (so that the address shortcut does not
  // answer), equal, and different in each single byte; a shorter or longer text differs.
  for (std::size_t n = 0; n <= 24; ++n) {
    std::string a(n, 'x'), b(n, 'x');
    for (std::size_t i = 0; i < n; ++i) a[i] = b[i] = static_cast<char>('a' + i);
    EXPECT_TRUE(trace::same_text(a, b)) << n;
    EXPECT_TRUE(trace::same_text(a, a)) << n;
    for (std::size_t i = 0; i < n; ++i) {
      std::string c = b;
      c[i] = static_cast<char>(c[i] ^ 0x20);
      EXPECT_FALSE(trace::same_text(a, c)) << n << " byte " << i;
      EXPECT_FALSE(trace::same_text(c, a)) << n << " byte " << i;
    }
    EXPECT_FALSE(trace::same_text(a, b + "y")) << n;
    if (n > 0) EXPECT_FALSE(trace::same_text(std::string_view(a).substr(0, n - 1), b)) << n;
  }
  // The same address, another length: different.
  const std::string_view t = "delivered_and_more";
  EXPECT_FALSE(trace::same_text(t.substr(0, 9), t.substr(0, 10)));
}

TEST(Trace, EverySlotOfARecordEntersTheFingerprint) {
  const auto fp = [](const TraceRecord& r) {
    FingerprintSink s;
    s.record(r);
    return s.value();
  };
  const TraceRecord base{Time::from_ns(5), "msg.rx", 2, 3, 4, 5, 6, 7, "delivered", {0.1, 0.2, 0.3, 0.4, 0.5, 0.6}, 6};
  std::vector<TraceRecord> changed(16, base);
  changed[0].t = Time::from_ns(6);
  changed[1].kind = "msg.tx";
  changed[2].node = 3;
  changed[3].peer = 2;
  changed[4].a = 5;
  changed[5].b = 4;
  changed[6].c = 7;
  changed[7].d = 6;
  changed[8].cause = "delivere";
  for (int i = 0; i < 6; ++i) changed[static_cast<std::size_t>(9 + i)].v[static_cast<std::size_t>(i)] += 1e-6;
  changed[15].nv = 5;
  std::set<std::uint64_t> seen{fp(base)};
  for (std::size_t i = 0; i < changed.size(); ++i) EXPECT_TRUE(seen.insert(fp(changed[i])).second) << "slot change " << i;
  // Two values swapped between slots are two changes, not none.
  TraceRecord swapped = base;
  std::swap(swapped.a, swapped.b);
  EXPECT_NE(fp(swapped), fp(base));
  // Labels by content, whatever their storage, at every length around the 8-byte groups;
  // a change in the first or the last byte, or trailing NULs, is a different label.
  for (const std::string text : {"", "a", "msg.rx", "abcdefgh", "abcdefghi", "out_of_range", "0123456789abcdef0"}) {
    std::string copy = text;
    TraceRecord a = base, b = base;
    a.cause = text;
    b.cause = copy;
    EXPECT_EQ(fp(a), fp(b)) << text;
    for (const bool first : {true, false}) {
      if (copy.empty()) break;
      std::string other = copy;
      (first ? other.front() : other.back()) ^= 1;
      b.cause = other;
      EXPECT_NE(fp(a), fp(b)) << text << (first ? ": its first byte" : ": its last byte");
    }
    const std::string padded = copy + std::string(1, '\0');
    b.cause = padded;
    EXPECT_NE(fp(a), fp(b)) << text << ": with a NUL after it";
  }
  const std::string one("\x01", 1), two("\x02\x00", 2);
  TraceRecord a = base, b = base;
  a.cause = one;
  b.cause = two;
  EXPECT_NE(fp(a), fp(b)) << "labels whose length and first byte differ alike";
  // What is not hashed: the wall-clock field, the blob, the values beyond nv.
  TraceRecord same = base;
  same.wall = 0.123;
  same.blob = "bytes";
  EXPECT_EQ(fp(same), fp(base));
  TraceRecord three = base, three_more = base;
  three.nv = three_more.nv = 3;
  three_more.v[4] = 99;
  EXPECT_EQ(fp(three), fp(three_more));
}

TEST(Trace, FingerprintRoundsValuesHalfAwayFromZeroLikeLlround) {
  const auto fp = [](double v) {
    FingerprintSink s(1.0);  // quantum 1: the value itself is rounded
    s.record(TraceRecord{Time::from_ns(1), "x", 0, 0, 0, 0, 0, 0, "", {v}, 1});
    return s.value();
  };
  const double below_half = std::nextafter(0.5, 0.0);
  for (const double v : {0.0, 0.5, -0.5, 1.5, 2.5, -2.5, below_half, -below_half, 4503599627370495.5, -4503599627370495.5,
                         9007199254740993.0, 1e18, -1e18, 123456.49999999999, 7.5000000000000009})
    EXPECT_EQ(fp(v), fp(static_cast<double>(std::llround(v)))) << std::setprecision(20) << v;
  EXPECT_NE(fp(2.5), fp(2.0));
  EXPECT_NE(fp(-2.5), fp(-2.0));
  EXPECT_NE(fp(below_half), fp(1.0));
  // Beyond the rounding range, values saturate; NaN is a word of its own.
  EXPECT_EQ(fp(1e19), fp(1e300));
  EXPECT_EQ(fp(-1e19), fp(-1e300));
  EXPECT_NE(fp(1e19), fp(-1e19));
  EXPECT_NE(fp(std::nan("")), fp(-1e19));
  EXPECT_NE(fp(std::nan("")), fp(0.0));
}

// ---- trace kinds -----------------------------------------------------------------------

namespace {
// Every field of k set to a value of its own (field i: 10 + i, 100 + i, 0.5 + i, ...).
template <class K>
K distinct_values() {
  static const std::string_view texts[] = {"f0", "f1", "f2", "f3", "f4", "f5", "f6", "f7", "f8", "f9"};
  K k;
  for (std::size_t i = 0; i < K::kFields.size(); ++i) {
    const auto n = static_cast<std::int32_t>(i);
    std::visit(
        [&](auto m) {
          using V = std::remove_reference_t<decltype(k.*m)>;
          if constexpr (std::is_same_v<V, std::string_view>) k.*m = texts[i];
          else if constexpr (std::is_same_v<V, MessageLabel>) k.*m = MessageLabel{1, 2 + static_cast<std::uint32_t>(n), 3};
          else if constexpr (std::is_same_v<V, Time>) k.*m = Time::from_ns(1000 + n);
          else if constexpr (std::is_same_v<V, std::optional<double>>) k.*m = 0.25 + n;
          else if constexpr (std::is_same_v<V, double>) k.*m = 0.5 + n;
          else k.*m = static_cast<V>(10 + n);
        },
        K::kFields[i].member);
  }
  return k;
}
bool none(const TraceRecord& r, trace::Slot s) {
  using trace::Slot;
  switch (s) {
    case Slot::node: return r.node == -1;
    case Slot::peer: return r.peer == -1;
    case Slot::a: return r.a == 0;
    case Slot::b: return r.b == 0;
    case Slot::c: return r.c == 0;
    case Slot::d: return r.d == 0;
    case Slot::cause: return r.cause.empty();
    case Slot::wall: return r.wall == -1;
    case Slot::blob: return r.blob.empty();
    default: return static_cast<int>(s) - static_cast<int>(Slot::v0) >= r.nv;
  }
}
}  // namespace

TEST(TraceKinds, EveryKindHasItsOwnNameAndEveryFieldItsOwnNameAndSlot) {
  std::set<std::string_view> kinds;
  trace::for_each_kind([&]<class K>(std::type_identity<K>) {
    EXPECT_TRUE(kinds.insert(K::kName).second) << K::kName;
    std::set<std::string_view> names;
    std::set<trace::Slot> slots;
    for (const auto& f : K::kFields) {
      EXPECT_TRUE(names.insert(f.name).second) << K::kName << "." << f.name;
      EXPECT_TRUE(slots.insert(f.slot).second) << K::kName << "." << f.name;
      // A kind with a table of its own (or a second one) names each field's column there;
      // a kind stored only in records is stored slot by slot and names none.
      const bool own_table = K::kTable != trace::LogTable::records || K::kAlso != trace::LogTable::none;
      EXPECT_EQ(f.column.empty(), !own_table) << K::kName << "." << f.name;
    }
  });
  EXPECT_EQ(kinds.size(), 14u);
}

TEST(TraceKinds, ToRecordPutsEveryFieldInItsDeclaredSlotAndFromReadsItBack) {
  trace::for_each_kind([&]<class K>(std::type_identity<K>) {
    const K k = distinct_values<K>();
    const TraceRecord r = trace::to_record(k, Time::from_ns(7));
    EXPECT_EQ(r.kind, K::kName);
    EXPECT_EQ(r.t, Time::from_ns(7));
    std::set<trace::Slot> declared;
    for (const auto& f : K::kFields) {
      declared.insert(f.slot);
      EXPECT_FALSE(none(r, f.slot)) << K::kName << "." << f.name << " is not in its slot";
    }
    for (int s = 0; s <= static_cast<int>(trace::Slot::blob); ++s)
      if (!declared.count(static_cast<trace::Slot>(s)))
        EXPECT_TRUE(none(r, static_cast<trace::Slot>(s))) << K::kName << ": slot " << s << " is written but not declared";
    EXPECT_TRUE(trace::same_bits(r, trace::to_record(trace::from<K>(r), r.t))) << K::kName;
    EXPECT_TRUE(trace::fits<K>(r)) << K::kName;
  });
}

TEST(TraceKinds, NamedFieldsLandInTheSlotsTheLogAndTheFingerprintHaveAlwaysRead) {
  // plant.step: node = robot, v = (x, y, theta1, theta2, phi); admm.iter: a = cycle,
  // b = iteration, c = solver iterations, v = (primal, dual, cost, status), wall = solve
  // time; msg.rx: v0 = delay only when delivered.
  const TraceRecord p = trace::to_record(trace::PlantStep{.robot = 3, .x = 1, .y = 2, .theta1 = 0.5, .theta2 = 0.25, .phi = -1},
                                         Time::from_ns(5));
  EXPECT_EQ(p.node, 3);
  EXPECT_EQ(p.nv, 5);
  EXPECT_EQ(p.v[0], 1);
  EXPECT_EQ(p.v[3], 0.25);
  EXPECT_EQ(p.v[4], -1);
  const TraceRecord a = trace::to_record(trace::AdmmIter{.robot = 1, .cycle = 4, .iteration = 2, .solver_iterations = 9,
                                                         .primal_residual = 0.1, .dual_residual = 0.2, .cost = 3, .status = 1,
                                                         .solve_time_s = 1e-5},
                                         Time{});
  EXPECT_EQ(std::make_tuple(a.a, a.b, a.c, a.nv), std::make_tuple(4, 2, 9, 4));
  EXPECT_EQ(a.v[3], 1.0);
  EXPECT_EQ(a.wall, 1e-5);
  trace::MsgRx rx{.src = 0, .dst = 1, .id = 8, .label = {2, 3, 4}, .size_bytes = 60, .t_sent = Time::from_ns(9), .fate = "random_loss",
                  .delay_s = {}};
  EXPECT_EQ(trace::to_record(rx, Time::from_ns(9)).nv, 0);
  rx.delay_s = 0.01;
  const TraceRecord d = trace::to_record(rx, Time::from_ns(10));
  EXPECT_EQ(std::make_tuple(d.node, d.peer, d.a, d.b, d.c, d.d, d.nv), std::make_tuple(0, 1, 8, MessageLabel{2, 3, 4}.packed(), 60, 9, 1));
  EXPECT_EQ(trace::from<trace::MsgRx>(d).delay_s, 0.01);
}

TEST(TraceKinds, ARecordWithAFieldItsKindDoesNotDeclareOrCannotHoldDoesNotFit) {
  const TraceRecord p = trace::to_record(trace::PlantStep{.robot = 3}, Time{});
  TraceRecord with_peer = p, with_v5 = p, with_wall = p;
  with_peer.peer = 2;
  with_v5.nv = 6;
  with_wall.wall = 0.5;
  EXPECT_TRUE(trace::fits<trace::PlantStep>(p));
  EXPECT_FALSE(trace::fits<trace::PlantStep>(with_peer));
  EXPECT_FALSE(trace::fits<trace::PlantStep>(with_v5));
  EXPECT_FALSE(trace::fits<trace::PlantStep>(with_wall));
  EXPECT_FALSE(trace::fits<trace::AdmmIter>(p));  // another kind
  TraceRecord a = trace::to_record(trace::AdmmIter{.robot = 0}, Time{});
  a.v[3] = 1.5;  // status is an integer
  EXPECT_FALSE(trace::fits<trace::AdmmIter>(a));
  a.v[3] = -0.0;  // would come back as +0
  EXPECT_FALSE(trace::fits<trace::AdmmIter>(a));
  a.v[3] = 1e300;  // out of range of an integer field: no undefined behaviour, no fit
  EXPECT_FALSE(trace::fits<trace::AdmmIter>(a));
}

TEST(TraceKinds, TableOfNamesTheLogTableOfEachKind) {
  EXPECT_EQ(trace::table_of("msg.tx"), trace::LogTable::broadcasts);
  EXPECT_EQ(trace::table_of("msg.rx"), trace::LogTable::receptions);
  EXPECT_EQ(trace::table_of("plant.step"), trace::LogTable::states);
  EXPECT_EQ(trace::table_of("admm.iter"), trace::LogTable::admm);
  EXPECT_EQ(trace::table_of("topology"), trace::LogTable::records);
  EXPECT_EQ(trace::table_of("no.such.kind"), trace::LogTable::records);
  static_assert(trace::table_of("plant.step") == trace::LogTable::states);
}

TEST(Ops, DeadlineAtNowIsReachedAfterTheEventsAlreadyScheduledForNow) {
  // Expectation: receive_until(now) does not time out at once; a message sent by an event
  // already queued for this instant is still received.
  Simulation sim;
  Mailbox<int> box(sim);
  int got = -1;
  sim.spawn([](Simulation& s, Mailbox<int>& b, int& g) -> Task<void> {
    auto r = co_await b.receive_until(s.now());
    g = r ? *r : -2;
  }(sim, box, got), "rx");
  sim.schedule_at(Time{}, [&] { box.send(3); });  // queued after the spawn, same instant
  sim.run();
  EXPECT_EQ(got, 3);
  EXPECT_EQ(sim.now().ns(), 0);
}

TEST(Simulation, RunBeforeStopsAtTheStartOfAnInstant) {
  // Expectation: events strictly before t run and now() becomes t, but none of the events
  // at t has run yet, so the caller acts before all of them.
  Simulation sim;
  std::vector<int> order;
  sim.schedule_at(Time::from_ns(5), [&] { order.push_back(5); });
  sim.schedule_at(Time::from_ns(10), [&] { order.push_back(10); });
  sim.run_before(Time::from_ns(10));
  EXPECT_EQ(order, std::vector<int>{5});
  EXPECT_EQ(sim.now().ns(), 10);
  order.push_back(-1);  // the caller's action at the start of t = 10
  sim.run();
  EXPECT_EQ(order, (std::vector<int>{5, -1, 10}));
}
