// dmpcsim sweep: a batch of runs over a grid of parameter values and seeds.
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <memory>
#include <thread>

#include "command.hpp"
#include "dmpc/sweep/sweep.hpp"

namespace dmpc::cli {

namespace {

constexpr const char* kSweepHelp = R"(
Runs every combination of the sweep's axes for each of its seeds (proto/sweep.proto,
docs/SWEEPS.md), N runs at a time, each as its own dmpcsim process. Every run is checked
before any starts: a bad axis value is reported with the sweep file's line and the
scenario field, and nothing runs. Each run writes DIR/runs/rNNNNN/summary.json (and
run.sqlite with --db); a run that fails is recorded with its error in
DIR/runs/rNNNNN/error.txt and the sweep goes on. At the end DIR/results.sqlite and
DIR/results.csv hold one row per run (axis values, seed, every metric) and one per
combination (n, mean, sd and a 95% confidence interval of each metric).

Running the same command again skips the runs already done, so an interrupted sweep
resumes where it stopped. SIGINT interrupts the running runs (they run again on resume),
writes the results of the runs done and exits with 130.

--shard I/N runs only the runs whose index modulo N is I - 1 (deterministic; combine the
shards' directories with dmpcsim merge). --emit-slurm SHARDS writes DIR/sweep.slurm (a
job array of SHARDS shards, -j cores each) and DIR/merge.slurm, and runs nothing.

--threads N runs each run's solves on N threads (dmpcsim run --threads); -j and
--threads compose (-j 2 --threads 2 keeps up to 4 threads busy). The results do not
depend on either.

--set PATH=VALUE means what a set: line of the sweep file means (applied after them, in
order): the stored DIR/sweep.textproto gets the lines, and a resume with other --set values
is a resume of an edited sweep (its unchanged runs are kept).

examples:
  dmpcsim sweep app/examples/sweep_small.textproto --out small -j 2 --quiet
  dmpcsim sweep app/examples/sweep_small.textproto --set duration_s=1 --out short -j 2 --quiet
  dmpcsim sweep app/examples/sweep_small.textproto --out slurm --emit-slurm 2

Exit status: 0 when every run of the shard was attempted (some may have failed: see the
status and error columns), 2 for a bad sweep file or usage, 130 if interrupted.
)";

struct SweepArgs {
  std::string file, shard;
  std::vector<std::string> sets;  // --set PATH=VALUE, as the sweep file's set: lines
  study::SweepOptions opt;
  unsigned slurm = 0;
  bool quiet = false;
};

int emit_slurm(const SweepArgs& a, const study::SweepPlan& plan, unsigned jobs) {
  const auto paths = study::write_slurm(plan, a.file, a.opt.out_dir, a.slurm, a.opt.dmpcsim, jobs, a.opt.threads);
  if (a.slurm > plan.runs.size())
    std::fprintf(stderr, "dmpcsim sweep: warning: --emit-slurm %u shards for %zu runs: %zu of the array's tasks have no run\n",
                 a.slurm, plan.runs.size(), a.slurm - plan.runs.size());
  std::printf("wrote %s and %s (%zu runs in %u shards). Submit with:\n  jid=$(sbatch --parsable %s)\n  sbatch "
              "--dependency=afterok:$jid %s\n",
              paths[0].c_str(), paths[1].c_str(), plan.runs.size(), a.slurm, study::shell_word(paths[0]).c_str(),
              study::shell_word(paths[1]).c_str());
  return kOk;
}

void print_report(const study::SweepPlan& plan, const study::SweepOptions& opt, const study::SweepReport& rep, double wall) {
  const auto s = [](std::size_t n) { return n == 1 ? "" : "s"; };
  std::printf("sweep %s: %zu run%s in this %s (%zu combination%s x %zu seed%s in all); %zu already done, %zu ran, %zu failed, "
              "%zu not run; %.1f s on %u worker%s\n  results: %s/results.sqlite, %s/results.csv\n",
              plan.name.c_str(), rep.planned, s(rep.planned), opt.shard.count > 1 ? "shard" : "sweep", plan.combinations,
              s(plan.combinations), plan.seeds.size(), s(plan.seeds.size()), rep.skipped, rep.ran, rep.failed, rep.pending, wall,
              opt.jobs, s(opt.jobs), opt.out_dir.c_str(), opt.out_dir.c_str());
  if (rep.failed) std::printf("  failed runs: see the status and error columns, and runs/rNNNNN/error.txt\n");
}

int sweep_main(SweepArgs& a, bool jobs_given) {
  if (!a.shard.empty()) a.opt.shard = study::parse_shard(a.shard);
  const study::SweepPlan plan = study::load_sweep(a.file, a.sets);
  a.opt.dmpcsim = self_binary();
  if (a.slurm) return emit_slurm(a, plan, jobs_given ? a.opt.jobs : 1);
  // Without SA_RESTART, so that a signal to this process alone (kill, a batch system)
  // interrupts its wait for the runs at once rather than when the next run ends.
  catch_interrupts(false);
  a.opt.progress = !a.quiet && ::isatty(STDERR_FILENO);
  a.opt.should_stop = [] { return interrupted(); };
  const auto t0 = std::chrono::steady_clock::now();
  const study::SweepReport rep = study::run_sweep(plan, a.opt);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!a.quiet || rep.interrupted) print_report(plan, a.opt, rep, wall);
  if (rep.interrupted) {
    std::fprintf(stderr, "dmpcsim sweep: error: interrupted; run the same command again to resume\n");
    return kInterrupted;
  }
  return kOk;
}

}  // namespace

Runner add_sweep_command(CLI::App& root) {
  auto a = std::make_shared<SweepArgs>();
  a->opt.jobs = std::max(1u, std::thread::hardware_concurrency());
  CLI::App* sub = root.add_subcommand("sweep", "run a batch of scenarios (text-format dmpc.sweep.Sweep) in parallel");
  sub->add_option("FILE", a->file, "the sweep file")->required();
  sub->add_option("-o,--out", a->opt.out_dir, "the output directory (created if needed)")->type_name("DIR")->required();
  CLI::Option* jobs = sub->add_option("-j,--jobs", a->opt.jobs, "runs at a time (default: the number of cores)")
                          ->type_name("N")->check(CLI::Range(1u, 999999u));
  sub->add_option("--threads", a->opt.threads,
                  "threads of each run (dmpcsim run --threads): -j runs at a time, each on N threads; the results are the same")
      ->type_name("N")->check(CLI::Range(1u, 256u));
  sub->add_option("--set", a->sets,
                  "overrides one scenario field of every run (PATH=VALUE, as dmpcsim run --set), applied after the sweep "
                  "file's own set: lines and before the axes; the same as a set: line (docs/SWEEPS.md). Repeatable")
      ->allow_extra_args(false);
  sub->add_option("--shard", a->shard, "run only shard I of N (see below)")->type_name("I/N");
  sub->add_flag("--db", a->opt.keep_logs, "keep every run's event log (runs/rNNNNN/run.sqlite)");
  sub->add_flag("--retry-failed", a->opt.retry_failed, "run again the runs recorded as failed (default: keep their error)");
  sub->add_option("--emit-slurm", a->slurm, "write Slurm scripts for SHARDS shards and run nothing")
      ->type_name("SHARDS")->check(CLI::Range(1u, 999999u));
  sub->add_flag("-q,--quiet", a->quiet, "no progress bar and no closing summary");
  sub->footer(kSweepHelp);
  return [a, jobs] { return sweep_main(*a, jobs->count() > 0); };
}

}  // namespace dmpc::cli
