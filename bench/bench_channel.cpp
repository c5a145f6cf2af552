// BM_Channel: CPU time per simulated frame of the shared wireless channel (netsim/radio.hpp)
// on the cluster workloads of the ns-3 peer (bench/peers/wifi_workloads.py,
// cluster_<n>_<period>_stag): n nodes on a 3 m circle, all in reach of each other,
// 100-byte MPDUs, node i at offset i * period / n, duration min(10 s, 500 periods, 10000
// frames in all). The workload text is written here exactly as wifi_workloads.py writes it
// (%.9f times, %.6f positions) and read by the same parser as `dmpcsim traffic`, so the
// schedule is the one ns-3 runs. bench/peers/compare_ns3.sh sets it against ns-3's CPU per
// frame measured in the same run.
//
// Counters: us_per_frame (CPU inside the event loop / frames sent, as ns3_wifi.cc's
// cpu_per_frame_us), frames, delivery (the ratio over in-reach pairs).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

#include "dmpc/netsim/traffic.hpp"

namespace {

std::string cluster_stag(int n, int period_ms) {
  const double per = period_ms / 1000.0;
  const double dur = std::min({10.0, 500 * per, 10000 * per / n});
  char buf[160];
  std::string s;
  std::snprintf(buf, sizeof buf, "duration_s %.9f\nmpdu_bytes 100\n", dur);
  s += buf;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * std::numbers::pi * i / n;
    std::snprintf(buf, sizeof buf, "node %d %.6f %.6f %.9f %.9f\n", i, 3 * std::cos(a), 3 * std::sin(a), i * per / n, per);
    s += buf;
  }
  return s;
}

void BM_Channel(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0)), period_ms = static_cast<int>(state.range(1));
  const dmpc::netsim::Workload w =
      dmpc::netsim::parse_workload(cluster_stag(n, period_ms), "cluster_" + std::to_string(n) + "_" + std::to_string(period_ms) + "_stag");
  double run_cpu = 0, frames = 0, delivery = 0;
  for (auto _ : state) {
    const dmpc::netsim::TrafficResult r = dmpc::netsim::run_traffic(w);
    run_cpu += r.run_cpu_s;
    frames += static_cast<double>(r.frames);
    delivery = r.delivery_ratio;
    benchmark::DoNotOptimize(r.delivered);
  }
  state.counters["us_per_frame"] = frames > 0 ? 1e6 * run_cpu / frames : 0;
  state.counters["frames"] = frames / static_cast<double>(state.iterations());
  state.counters["delivery"] = delivery;
}

// The cluster sizes of issue #26 at a light, a medium, a saturated and an overloaded period.
BENCHMARK(BM_Channel)
    ->ArgsProduct({{5, 10, 20, 40}, {100, 20, 5, 2}})
    ->ArgNames({"n", "period_ms"})
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime();

}  // namespace

BENCHMARK_MAIN();
