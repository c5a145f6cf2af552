// Engine benchmarks. BM_Hold/<K> is the classic hold model: K pending events, each of which
// on firing reschedules itself at now + Exp(1 ms) (rounded to ns, +1 ns as in the ns-3
// peer in ../shared/peers/ns3_hold.cc). items_per_second = events per second.
#include <benchmark/benchmark.h>

#include <vector>

#include "dmpc/core/mailbox.hpp"
#include "dmpc/core/rng.hpp"
#include "dmpc/core/simulation.hpp"
#include "dmpc/core/trace.hpp"

using namespace dmpc;
using namespace dmpc::literals;

namespace {

struct Hold {
  Simulation sim;
  RngStream rng{1, stream_key("bench.hold")};
  std::uint64_t remaining = 0;

  static void fire(void* p, bool run) {
    if (!run) return;
    auto* h = static_cast<Hold*>(p);
    if (h->remaining == 0) return;
    --h->remaining;
    h->sim.schedule_after(h->delay(), Action{&fire, h});
  }
  Duration delay() { return Duration::nanoseconds(static_cast<std::int64_t>(rng.exponential(1e6)) + 1); }
};

void BM_Hold(benchmark::State& state) {
  const auto k = static_cast<std::size_t>(state.range(0));
  const std::uint64_t per_iter = 1'000'000;
  Hold h;
  for (std::size_t i = 0; i < k; ++i) h.sim.schedule_after(h.delay(), Action{&Hold::fire, &h});
  // Warm up so the queue has its steady-state shape.
  h.remaining = 2 * k;
  while (h.remaining > 0) h.sim.step();
  for (auto _ : state) {
    h.remaining = per_iter;
    while (h.remaining > 0) h.sim.step();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * per_iter));
}
BENCHMARK(BM_Hold)->Arg(1000)->Arg(100000)->Unit(benchmark::kMillisecond);

// Coroutine sleep/resume: P processes each sleeping Exp(1 ms) in a loop.
void BM_CoroutineSleep(benchmark::State& state) {
  const auto procs = static_cast<int>(state.range(0));
  Simulation sim;
  std::uint64_t wakeups = 0;
  for (int i = 0; i < procs; ++i)
    sim.spawn([](Simulation& s, std::uint64_t& w, int id) -> Task<void> {
      RngStream r(1, stream_key("bench.sleep", static_cast<std::uint64_t>(id)));
      for (;;) {
        co_await s.sleep_for(Duration::nanoseconds(static_cast<std::int64_t>(r.exponential(1e6)) + 1));
        ++w;
      }
    }(sim, wakeups, i), "sleeper");
  for (auto _ : state) {
    const std::uint64_t target = wakeups + 1'000'000;
    while (wakeups < target) sim.step();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * 1'000'000));
}
BENCHMARK(BM_CoroutineSleep)->Arg(1000)->Unit(benchmark::kMillisecond);

// Mailbox throughput: a producer sends a batch of 64 messages to a consumer that waits with
// a timeout on each receive. items = messages received.
void BM_MailboxSendReceive(benchmark::State& state) {
  Simulation sim;
  Mailbox<std::uint64_t> box(sim);
  std::uint64_t received = 0;
  sim.spawn([](Simulation& s, Mailbox<std::uint64_t>& b) -> Task<void> {
    for (std::uint64_t i = 0;; ++i) {
      for (int k = 0; k < 64; ++k) b.send(i);
      co_await s.sleep_for(1_us);
    }
  }(sim, box), "producer");
  sim.spawn([](Mailbox<std::uint64_t>& b, std::uint64_t& n) -> Task<void> {
    for (;;) {
      auto m = co_await b.receive(1_ms);
      if (m) ++n;
    }
  }(box, received), "consumer");
  for (auto _ : state) {
    const std::uint64_t target = received + 1'000'000;
    while (received < target) sim.step();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * 1'000'000));
}
BENCHMARK(BM_MailboxSendReceive)->Unit(benchmark::kMillisecond);

}  // namespace

// The fingerprint's cost per record, on the mix of a swarm run: per broadcast one msg.tx and
// eight msg.rx (four delivered, four out of range), and an admm.iter now and then.
void BM_Fingerprint(benchmark::State& state) {
  std::vector<TraceRecord> mix;
  for (int b = 0; b < 64; ++b) {
    TraceRecord tx{.t = Time::from_ns(100'000'000LL * b), .kind = "msg.tx", .node = b % 10, .a = b, .b = 7LL << 56, .c = 180};
    mix.push_back(tx);
    for (int r = 0; r < 8; ++r) {
      TraceRecord rx = tx;
      rx.kind = "msg.rx";
      rx.peer = r;
      rx.cause = r < 4 ? "delivered" : "out_of_range";
      rx.v = {r < 4 ? 0.0 : 0.0, 0.1 * b};
      rx.nv = 2;
      mix.push_back(rx);
    }
    if (b % 4 == 0) mix.push_back({.t = tx.t, .kind = "admm.iter", .node = b % 10, .a = b, .b = 3, .v = {1e-3, 2e-4, 0.5, 12.0}, .nv = 4});
  }
  FingerprintSink fp;
  for (auto _ : state)
    for (const TraceRecord& r : mix) fp.record(r);
  benchmark::DoNotOptimize(fp.value());
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * mix.size()));
}
BENCHMARK(BM_Fingerprint);

BENCHMARK_MAIN();
