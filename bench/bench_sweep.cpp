// BM_Sweep40/jobs:J: wall time of `dmpcsim sweep bench/sweep40.textproto -j J` (40 runs of
// the paper scenario, each its own process), from scratch each repetition (the output
// directory is removed first, outside the timing). items_per_second = runs per second.
// The speed-up is the ratio of the two means; the target is >= 1.8 with -j 2.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>

#include "dmpc/sweep/sweep.hpp"

using namespace dmpc;

namespace {

void BM_Sweep40(benchmark::State& state) {
  const study::SweepPlan plan = study::load_sweep(std::string(DMPC_SOURCE_DIR) + "/bench/sweep40.textproto");
  study::SweepOptions opt;
  opt.out_dir = (std::filesystem::temp_directory_path() / ("dmpc-bench-sweep-" + std::to_string(::getpid()))).string();
  opt.dmpcsim = DMPCSIM_BIN;
  opt.jobs = static_cast<unsigned>(state.range(0));
  for (auto _ : state) {
    state.PauseTiming();
    std::filesystem::remove_all(opt.out_dir);
    state.ResumeTiming();
    const study::SweepReport r = study::run_sweep(plan, opt);
    if (r.ran != plan.runs.size() || r.failed) state.SkipWithError("runs failed");
  }
  std::filesystem::remove_all(opt.out_dir);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * plan.runs.size()));
}
BENCHMARK(BM_Sweep40)->ArgName("jobs")->Arg(1)->Arg(2)->Unit(benchmark::kSecond)->UseRealTime()->Iterations(1)->Repetitions(3);

}  // namespace

BENCHMARK_MAIN();
