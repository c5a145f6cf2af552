// Loopback latency between two robot sockets of the live runtime (docs/PERFORMANCE.md,
// "Live mode"): node 0 broadcasts a beacon datagram (the 72-byte header and a beacon
// Envelope) to node 1, which reads and decodes it; the real send-to-read latency of every
// datagram is kept by the transport, and its p50/p99 are the counters. One datagram in
// flight at a time, so the figure is the stack's latency, not a queue's.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>

#include "dmpc/agents/robot.hpp"
#include "dmpc/live/udp_transport.hpp"
#include "wire.pb.h"

namespace {

using namespace dmpc;

struct Sink final : netsim::Receiver {
  void on_receive(const netsim::Delivery&) override {}
};

double quantile_us(std::vector<std::int64_t> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const auto rank = static_cast<std::size_t>(q * static_cast<double>(v.size()));
  return static_cast<double>(v[std::min(rank, v.size() - 1)]) * 1e-3;
}

void BM_LiveLoopbackLatency(benchmark::State& state) {
  boost::asio::io_context io;
  Simulation sim;
  NullSink trace;
  live::RealtimeClock clock(1);
  netsim::MediumConfig mc;
  mc.range.range = 10;
  live::UdpTransport net(io, sim, mc, live::UdpConfig{}, trace, clock);
  Sink a, b;
  net.add_node({0, 0}, a);
  net.add_node({1, 0}, b);
  net.start();
  wire::Envelope env;
  env.set_schema_version(agents::kSchemaVersion);
  env.set_sender(0);
  env.set_kind(wire::Envelope::BEACON);
  env.mutable_beacon()->mutable_x()->set_x(0.0);
  const auto bytes = std::make_shared<const std::string>(env.SerializeAsString());
  for (auto _ : state) {
    const std::uint64_t before = net.stats().datagrams_read;
    net.broadcast(0, bytes, {wire::Envelope::BEACON, 0, 0});
    while (net.stats().datagrams_read == before) io.run_one_for(std::chrono::milliseconds(100));
    sim.run();
  }
  state.counters["p50_us"] = quantile_us(net.stats().latency_ns, 0.50);
  state.counters["p99_us"] = quantile_us(net.stats().latency_ns, 0.99);
  state.counters["lost"] = static_cast<double>(live::real_lost(net.stats()));
}
BENCHMARK(BM_LiveLoopbackLatency)->Unit(benchmark::kMicrosecond)->Iterations(20000);

}  // namespace

BENCHMARK_MAIN();
