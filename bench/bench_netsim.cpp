// Network benchmarks.
//  BM_Medium/<robots>: the peer workload of ../shared/peers/ns3_comm.cc: N static nodes
//    uniform in a square of side sqrt(N/2) m, each broadcasting 11 messages of 60 bytes
//    every 0.1 s to the nodes within 1 m, 10 us latency, 1 Mbit/s transmitters, 10% i.i.d.
//    loss, 60 s simulated. items_per_second = delivered messages per wall second.
//  BM_PaperScenario/<backend>: the networked paper scenario end to end (dmpcsim run).
#include <benchmark/benchmark.h>

#include <cmath>

#include "dmpc/run/runner.hpp"
#include "dmpc/core/rng.hpp"
#include "dmpc/netsim/medium.hpp"

using namespace dmpc;
using namespace dmpc::netsim;

namespace {

struct Counter final : Receiver {
  std::uint64_t n = 0, bytes = 0;
  void on_receive(const Delivery& d) override {
    ++n;
    bytes += d.bytes.size();
  }
};

struct Sender {
  Simulation* sim;
  Medium* medium;
  NodeId id;
  Bytes payload;
  Time end;
  static void fire(void* p, bool run) {
    if (!run) return;
    auto* s = static_cast<Sender*>(p);
    for (int k = 0; k < 11; ++k) s->medium->broadcast(s->id, s->payload, {});
    const Time next = s->sim->now() + Duration::from_seconds(0.1);
    if (next < s->end) s->sim->schedule_at(next, Action{&fire, s});
  }
};

void BM_Medium(benchmark::State& state) {
  const auto n = static_cast<int>(state.range(0));
  std::uint64_t delivered = 0, sent = 0;
  for (auto _ : state) {
    Simulation sim;
    NullSink trace;
    MediumConfig cfg;
    cfg.range.range = 1.0;
    cfg.trace_radius = 1.0;  // receivers are the nodes within 1 m, as in the peer
    cfg.loss.model = LossKind::bernoulli;
    cfg.loss.p = 0.1;
    cfg.latency.base_s = 10e-6;
    cfg.bandwidth_bps = 1e6;
    cfg.seed = 12345;
    Medium medium(sim, cfg, trace);
    Counter rx;
    RngStream pos(1, stream_key("bench.medium.pos"));
    const double side = std::sqrt(n / 2.0);
    for (int i = 0; i < n; ++i) medium.add_node({pos.uniform(0, side), pos.uniform(0, side)}, rx);
    auto payload = std::make_shared<const std::string>(60, 'x');
    std::vector<Sender> senders;
    senders.reserve(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) senders.push_back({&sim, &medium, i, payload, Time{} + Duration::from_seconds(60)});
    for (auto& s : senders) sim.schedule_at(Time{}, Action{&Sender::fire, &s});
    sim.run();
    delivered += rx.n;
    sent += medium.stats().sent;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(delivered));
  state.counters["delivered_per_run"] = static_cast<double>(delivered) / static_cast<double>(state.iterations());
  state.counters["broadcasts_per_run"] = static_cast<double>(sent) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_Medium)->Arg(8)->Arg(100)->Arg(1000)->Unit(benchmark::kMillisecond)->MinTime(2.0);

void BM_PaperScenario(benchmark::State& state, const std::string& backend) {
  const study::RunConfig rc = study::load_scenario(std::string(DMPC_SOURCE_DIR) + "/scenarios/paper.textproto",
                                               {{"solver.backend", "\"" + backend + "\""}});
  double min_d = 0;
  for (auto _ : state) min_d = study::run_scenario(rc).metrics.min_distance;
  state.counters["min_distance_m"] = min_d;
}
BENCHMARK_CAPTURE(BM_PaperScenario, newton, std::string("newton"))->Unit(benchmark::kMillisecond)->Iterations(5);
BENCHMARK_CAPTURE(BM_PaperScenario, ipopt, std::string("ipopt"))->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
