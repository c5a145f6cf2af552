// Swarm-scale benchmarks (docs/PERFORMANCE.md, "Swarm scale").
//  BM_Swarm/<N>: a generated scenario, N robots in two staggered rings of N/2 about a
//    circle of radius R = max(1, 0.8 N / (4 pi)) m (the curve), at R - 0.4 and R + 0.4 m,
//    the outer ring turned by half a step: about 0.8 m between neighbours on a ring and
//    0.89 m across, so each robot has 4 neighbours within the 1 m range at any N (constant
//    density). Ideal network, newton backend, 5 s simulated, no event log. Counters:
//    wall_s and cpu_s per simulated second (process CPU time: every thread).
//    `bench_swarm --print-scenario N [SECONDS]` prints that scenario as a .textproto.
//  BM_SwarmMetrics/<N>: compute_metrics (grid pair scan) on the states of that run.
//  BM_Lambda2/<N>: algebraic connectivity of the swarm's communication graph (the
//    staggered rings, 2 N edges) by sparse Lanczos; BM_Lambda2Dense/<N> the dense
//    eigendecomposition it replaces.
#include <benchmark/benchmark.h>

#include <Eigen/Dense>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <map>
#include <numbers>
#include <sstream>

#include "dmpc/agents/comm_graph.hpp"
#include "dmpc/agents/spatial_grid.hpp"
#include "dmpc/app/runner.hpp"

using namespace dmpc;

namespace {

double kSimSeconds = 5.0;  // the benchmark's; --print-scenario may set another

double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

std::vector<agents::Vec2> swarm_start(int n) {
  const double R = std::max(1.0, 0.8 * n / (4 * std::numbers::pi));
  const int per_ring = n / 2;
  std::vector<agents::Vec2> p;
  for (int i = 0; i < n; ++i) {
    const int ring = i % 2, k = i / 2;
    const int m = ring == 0 ? per_ring : n - per_ring;
    const double a = 2 * std::numbers::pi * (k + 0.5 * ring) / m;
    const double rr = R + (ring == 0 ? -0.4 : 0.4);
    p.emplace_back(rr * std::cos(a), rr * std::sin(a));
  }
  return p;
}

// The scenario as text, through the same loader as a .textproto file.
std::string swarm_scenario(int n) {
  const double R = std::max(1.0, 0.8 * n / (4 * std::numbers::pi));
  std::ostringstream o;
  o.precision(17);
  o << "name: \"swarm_" << n << "\"\nseed: 1\nduration_s: " << kSimSeconds << "\n"
    << "curve { name: \"circle\" params { key: \"r\" value: " << R << " } }\nrobots {\n";
  for (const auto& x : swarm_start(n)) o << "  start { x: " << x.x() << " y: " << x.y() << " }\n";
  o << "  radius_m: 0.3\n}\nsolver { backend: \"newton\" }\nadmm { n_max: 5 }\ntiming { dt_s: 0.1 }\n"
    << "network { range_m: 1.0 }\n";
  return o.str();
}

void BM_Swarm(benchmark::State& state) {
  const auto n = static_cast<int>(state.range(0));
  const app::RunConfig rc = app::load_scenario_text(swarm_scenario(n), "swarm_" + std::to_string(n));
  double wall = 0, cpu = 0, runs = 0, min_d = 0;
  std::uint64_t events = 0;
  for (auto _ : state) {
    const auto w0 = std::chrono::steady_clock::now();
    const double c0 = cpu_seconds();
    const app::RunResult r = app::run_scenario(rc);
    cpu += cpu_seconds() - c0;
    wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    runs += 1;
    min_d = r.metrics.min_distance;
    events = r.events;
  }
  state.counters["wall_s_per_sim_s"] = wall / runs / kSimSeconds;
  state.counters["cpu_s_per_sim_s"] = cpu / runs / kSimSeconds;
  state.counters["events"] = static_cast<double>(events);
  state.counters["min_distance_m"] = min_d;
}
BENCHMARK(BM_Swarm)->Arg(8)->Arg(100)->Iterations(3)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_Swarm)->Arg(1000)->Iterations(1)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();

// The states of a swarm run, 50 plant steps (5 s), for the metrics alone.
const app::RunResult& swarm_run(int n) {
  static std::map<int, app::RunResult> cache;
  auto it = cache.find(n);
  if (it == cache.end())
    it = cache.emplace(n, app::run_scenario(app::load_scenario_text(swarm_scenario(n), "swarm"))).first;
  return it->second;
}

void BM_SwarmMetrics(benchmark::State& state) {
  const auto n = static_cast<int>(state.range(0));
  const auto& r = swarm_run(n);
  for (auto _ : state) benchmark::DoNotOptimize(agents::compute_metrics(r.states, r.robots, 0.3));
  state.counters["steps"] = static_cast<double>(r.states.size()) / n;
}
BENCHMARK(BM_SwarmMetrics)->Arg(100)->Arg(1000)->Unit(benchmark::kMillisecond);

// The all-pairs scan the grid replaced, on the same states (one step).
void BM_PairScanAllPairs(benchmark::State& state) {
  const auto p = swarm_start(static_cast<int>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(agents::scan_pairs_all(p, 0.6));
}
void BM_PairScanGrid(benchmark::State& state) {
  const auto p = swarm_start(static_cast<int>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(agents::scan_pairs(p, 0.6));
}
BENCHMARK(BM_PairScanAllPairs)->Arg(100)->Arg(1000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PairScanGrid)->Arg(100)->Arg(1000)->Arg(10000)->Unit(benchmark::kMicrosecond);

std::vector<agents::GraphEdge> swarm_graph(int n) { return agents::scan_pairs(swarm_start(n), 1.0).close; }

void BM_Lambda2(benchmark::State& state) {
  const auto n = static_cast<int>(state.range(0));
  const auto e = swarm_graph(n);
  agents::AlgebraicConnectivity a;
  for (auto _ : state) benchmark::DoNotOptimize(a = agents::algebraic_connectivity(n, e));
  state.counters["lambda2"] = a.lambda2;
  state.counters["lanczos_steps"] = a.steps;
  state.counters["edges"] = static_cast<double>(e.size());
}
BENCHMARK(BM_Lambda2)->Arg(100)->Arg(1000)->Unit(benchmark::kMillisecond);

void BM_Lambda2Dense(benchmark::State& state) {
  const auto n = static_cast<int>(state.range(0));
  const auto e = swarm_graph(n);
  Eigen::MatrixXd L = Eigen::MatrixXd::Zero(n, n);
  for (const auto& [a, b] : e) {
    L(a, b) = L(b, a) = -1;
    L(a, a) += 1;
    L(b, b) += 1;
  }
  double l2 = 0;
  for (auto _ : state) l2 = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(L, Eigen::EigenvaluesOnly).eigenvalues()[1];
  state.counters["lambda2"] = l2;
}
BENCHMARK(BM_Lambda2Dense)->Arg(100)->Arg(1000)->Unit(benchmark::kMillisecond);

}  // namespace

// `bench_swarm --print-scenario N [SECONDS]` prints the generated scenario (for dmpcsim
// run, profiling and the 10,000-robot command); otherwise the benchmarks run.
int main(int argc, char** argv) {
  if (argc >= 3 && std::string(argv[1]) == "--print-scenario") {
    const int n = std::atoi(argv[2]);
    if (n < 2) {
      std::fprintf(stderr, "bench_swarm: --print-scenario N needs N >= 2 robots\n");
      return 2;
    }
    if (argc >= 4) kSimSeconds = std::atof(argv[3]);
    std::fputs(swarm_scenario(n).c_str(), stdout);
    return 0;
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
