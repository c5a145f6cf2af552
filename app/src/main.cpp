// dmpcsim: the command. The only target that sees every module.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <thread>
#include <string>
#include <vector>

#include <google/protobuf/stubs/logging.h>

#include "dmpc/app/replay.hpp"
#include "dmpc/app/runner.hpp"
#include "dmpc/app/sweep.hpp"

namespace {

volatile std::sig_atomic_t g_interrupted = 0;
void on_signal(int) { g_interrupted = 1; }

constexpr const char* kMainHelp = R"(dmpcsim - distributed MPC of robot teams over a simulated network

usage: dmpcsim <command> [options]

commands:
  run SCENARIO     run one scenario file (text-format dmpc.scenario.Scenario)
  replay LOG       re-execute a run from its event log and compare (--verify)
  export LOG       write a run's event log as CSV files (--csv DIR)
  sweep FILE       run a batch of scenarios (text-format dmpc.sweep.Sweep) in parallel
  merge DIR...     combine the output directories of sweep shards
  report PATH      plots and an index.html for a run log or a sweep directory

  dmpcsim <command> --help   describes the command's options.

Exit status: 0 success, 1 run-time failure, 2 bad input or usage, 130 interrupted.
)";

constexpr const char* kRunHelp = R"(usage: dmpcsim run SCENARIO [--seed N] [--set PATH=VALUE]... [--summary FILE] [--db FILE] [--quiet]

Runs the scenario in virtual time and prints a summary. The run is deterministic: the
same scenario and seed give the same event stream and fingerprint.

options:
  --seed N            overrides the scenario's seed (every random draw derives from it)
  --set PATH=VALUE    overrides one scenario field, e.g. --set network.loss.p=0.2,
                      --set admm.n_max=3, --set curve.params.a=0.05,
                      --set faults[0].t_s=12, --set 'network.loss={model: "bernoulli" p: 0.1}'.
                      Repeatable; applied in order.
  --summary FILE      writes the JSON summary to FILE (atomically: all or nothing)
  --db FILE           logs every event to the SQLite file FILE (replaced if it exists);
                      schema in docs/EVENTLOG.md. Committed every simulated second, so
                      after a crash the file opens with every committed batch; SIGINT or
                      SIGTERM commits what is pending, marks the run 'interrupted' and
                      exits with status 130.
  --quiet             no progress bar and no text summary
  -h, --help          this text

The progress bar (stderr) shows simulated time, speed and ETA; it is off when stderr is
not a terminal or with --quiet. Field names of the JSON summary: docs/SUMMARY.md.
)";

constexpr const char* kReplayHelp = R"(usage: dmpcsim replay LOG --verify
       dmpcsim replay LOG --network-from-log [--set PATH=VALUE]... [--summary FILE] [--db FILE] [--quiet]
       dmpcsim replay LOG --robot I

--verify re-executes the run stored in the event log LOG from its stored scenario and
seed, and compares every logged row (events, messages, states, admm; measured solve
times excepted) with the re-execution. Exit status 0 if identical; otherwise the first
divergent row is printed in both versions and the exit status is 1. The log of a run
that did not finish is compared as a prefix.

--network-from-log re-runs the stored scenario, changed by --set (a new controller,
say --set admm.n_max=1), under the network realisation recorded in LOG: each message
with a recorded counterpart, keyed by (src, dst, kind, cycle, iteration), is delivered
or dropped, with the same delay, as in the log; messages without one use the scenario's
network model. This gives common random numbers across controller variants. With
--set left out it reproduces the logged run exactly.

--robot I re-drives robot I alone from its logged inbox: the messages delivered to it
are injected at their logged times, in their logged order relative to its own records,
and everything it decides (plant steps, ADMM iterations, applied theta, its broadcasts
byte for byte) is compared with the log. Exit status 0 if all match; otherwise the
first mismatch is printed in both versions and the exit status is 1. For debugging one
robot.

options:
  --verify            compare with a re-execution
  --network-from-log  impose the recorded network on a (changed) re-run
  --robot I           re-drive robot I alone from its logged inbox
  --set PATH=VALUE    with --network-from-log: override a field of the stored scenario
  --summary FILE, --db FILE, --quiet   as for dmpcsim run
  -h, --help          this text
)";

constexpr const char* kExportHelp = R"(usage: dmpcsim export LOG --csv DIR

Writes the event log LOG as CSV files with a header row into DIR (created if needed):
trajectories.csv, message_fates.csv and residuals.csv (the SQL views, with units in the
column names) and run.csv, robots.csv, topology.csv and events.csv (the tables).

options:
  --csv DIR    the output directory
  -h, --help   this text
)";

constexpr const char* kSweepHelp = R"(usage: dmpcsim sweep FILE --out DIR [-j N] [--shard I/N] [--db] [--retry-failed] [--quiet]
       dmpcsim sweep FILE --out DIR --emit-slurm SHARDS [-j N]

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

options:
  --out DIR           the output directory (created if needed)
  -j N, --jobs N      runs at a time (default: the number of cores)
  --shard I/N         run only shard I of N: the runs whose index modulo N is I - 1
                      (deterministic; combine the shards' directories with dmpcsim merge)
  --db                keep every run's event log (runs/rNNNNN/run.sqlite)
  --retry-failed      run again the runs recorded as failed (default: keep their error)
  --emit-slurm SHARDS write DIR/sweep.slurm (a job array of SHARDS shards, -j cores each)
                      and DIR/merge.slurm, and run nothing
  --quiet             no progress bar and no closing summary
  -h, --help          this text

Exit status: 0 when every run of the shard was attempted (some may have failed: see the
status and error columns), 2 for a bad sweep file, 130 if interrupted.
)";

constexpr const char* kMergeHelp = R"(usage: dmpcsim merge DIR... --out DIR

Combines the output directories of the shards of one sweep (dmpcsim sweep --shard I/N)
into one directory with the same results.sqlite and results.csv as an unsharded sweep.
The inputs must hold the same sweep. Exit status 1 if runs of the sweep are missing
from every input (the results then cover the runs present).

options:
  --out DIR    the merged output directory
  -h, --help   this text
)";

constexpr const char* kReportHelp = R"(usage: dmpcsim report PATH -o DIR

Writes plots (PNG and SVG) and an index.html that shows them with a summary table, for
PATH a run's event log (run.sqlite, from dmpcsim run --db) or a sweep directory (or its
results.sqlite). Runs analysis/report.py with Debian's python3 and matplotlib (set
DMPC_PYTHON to use another interpreter).

options:
  -o DIR, --out DIR   the report directory (created if needed)
  -h, --help          this text
)";

int usage_error(const std::string& msg, const char* help) {
  std::fprintf(stderr, "dmpcsim: %s\n\n%s", msg.c_str(), help);
  return 2;
}

class Progress {
 public:
  explicit Progress(bool on) : on_(on), start_(std::chrono::steady_clock::now()) {}
  void operator()(double t, double T) {
    if (!on_) return;
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const int width = 30;
    const int filled = T > 0 ? static_cast<int>(width * t / T) : width;
    const double rate = wall > 0 ? t / wall : 0;
    const double eta = rate > 0 && T > t ? (T - t) / rate : 0.0;
    std::fprintf(stderr, "\r[%.*s%*s] %6.1f / %.1f s simulated  %7.1fx real time  ETA %4.0f s ", filled,
                 "##############################", width - filled, "", t, T, rate, eta);
    std::fflush(stderr);
  }
  void done() {
    if (on_) std::fprintf(stderr, "\n");
  }

 private:
  bool on_;
  std::chrono::steady_clock::time_point start_;
};

// Options that run and replay share: overrides and the outputs of a run.
struct RunOutputs {
  std::vector<dmpc::app::Override> overrides;
  std::string summary, db;
  bool quiet = false;
};

// Consumes argv[i] (and its value) if it is one of the shared options; returns false if not.
bool parse_shared(int argc, char** argv, int& i, RunOutputs& o) {
  const std::string a = argv[i];
  auto value = [&](const char* opt) -> std::string {
    if (i + 1 >= argc) throw std::invalid_argument(std::string(opt) + " needs a value");
    return argv[++i];
  };
  if (a == "--set") o.overrides.push_back(dmpc::app::parse_override(value("--set")));
  else if (a.rfind("--set=", 0) == 0) o.overrides.push_back(dmpc::app::parse_override(a.substr(6)));
  else if (a == "--summary") o.summary = value("--summary");
  else if (a == "--db") o.db = value("--db");
  else if (a == "--quiet" || a == "-q") o.quiet = true;
  else return false;
  return true;
}

// Runs a loaded scenario with the optional outputs; shared by run and replay.
int execute(const dmpc::app::RunConfig& rc, const RunOutputs& out, const dmpc::netsim::FateOracle* oracle) {
  const std::string& summary = out.summary;
  const std::string& db = out.db;
  const bool quiet = out.quiet;
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  Progress bar(!quiet && ::isatty(STDERR_FILENO));
  std::unique_ptr<dmpc::eventlog::EventLogWriter> log;
  if (!db.empty()) log = std::make_unique<dmpc::eventlog::EventLogWriter>(db, dmpc::app::run_info(rc));
  dmpc::app::RunOptions opt;
  opt.extra_sink = log.get();
  opt.progress = [&bar, &log](double t, double T) {
    if (log) log->flush();  // a committed batch per simulated second
    bar(t, T);
  };
  opt.should_stop = [] { return g_interrupted != 0; };
  opt.oracle = oracle;
  dmpc::app::RunResult res;
  try {
    res = dmpc::app::run_scenario(rc, opt);
  } catch (const std::exception& e) {
    bar.done();
    if (log) {
      try {
        log->finish("failed", e.what());
      } catch (...) {
      }
    }
    throw;
  }
  bar.done();
  if (log) log->write_field(dmpc::app::field_grid(rc, res));
  if (g_interrupted) {
    if (log) log->finish("interrupted", "", res.fingerprint, res.events);
    std::fprintf(stderr, "dmpcsim: interrupted at t = %.1f s; %s\n", res.sim_time_s,
                 log ? ("the log " + db + " holds every event up to then (status 'interrupted')").c_str() : "no summary written");
    return 130;
  }
  if (log) log->finish("finished", "", res.fingerprint, res.events, dmpc::app::summary_json(res));
  if (!summary.empty()) dmpc::app::write_file_atomic(summary, dmpc::app::summary_json(res));
  if (!quiet) {
    std::fputs(dmpc::app::summary_text(res).c_str(), stdout);
    if (oracle) std::printf("  replay        %llu receiver decisions imposed from the recorded network\n",
                            static_cast<unsigned long long>(res.imposed_fates));
  }
  return 0;
}

int cmd_run(int argc, char** argv) {
  std::string scenario;
  RunOutputs out;
  std::uint64_t seed = 0;
  bool have_seed = false;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    if (parse_shared(argc, argv, i, out)) continue;
    if (a == "-h" || a == "--help") {
      std::fputs(kRunHelp, stdout);
      return 0;
    } else if (a == "--seed") {
      if (i + 1 >= argc) throw std::invalid_argument("--seed needs a value");
      const std::string v = argv[++i];
      char* end = nullptr;
      errno = 0;
      seed = std::strtoull(v.c_str(), &end, 10);
      if (v.empty() || *end || errno || v[0] == '-') return usage_error("--seed: '" + v + "' is not a non-negative integer", kRunHelp);
      have_seed = true;
    } else if (!a.empty() && a[0] == '-') {
      return usage_error("run: unknown option '" + a + "'", kRunHelp);
    } else if (scenario.empty()) {
      scenario = a;
    } else {
      return usage_error("run: more than one scenario given ('" + scenario + "', '" + a + "')", kRunHelp);
    }
  }
  if (scenario.empty()) return usage_error("run: no scenario file given", kRunHelp);

  const dmpc::app::RunConfig rc = dmpc::app::load_scenario(scenario, out.overrides, have_seed ? &seed : nullptr);
  return execute(rc, out, nullptr);
}

int cmd_replay(int argc, char** argv) {
  std::string logf;
  RunOutputs out;
  bool verify = false, from_log = false;
  int robot = -1;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    if (parse_shared(argc, argv, i, out)) continue;
    if (a == "-h" || a == "--help") {
      std::fputs(kReplayHelp, stdout);
      return 0;
    } else if (a == "--robot") {
      if (i + 1 >= argc) return usage_error("--robot needs a robot number", kReplayHelp);
      const std::string v = argv[++i];
      if (v.empty() || v.find_first_not_of("0123456789") != std::string::npos)
        return usage_error("--robot: '" + v + "' is not a robot number", kReplayHelp);
      robot = std::stoi(v);
    } else if (a == "--verify") {
      verify = true;
    } else if (a == "--network-from-log") {
      from_log = true;
    } else if (!a.empty() && a[0] == '-') {
      return usage_error("replay: unknown option '" + a + "'", kReplayHelp);
    } else if (logf.empty()) {
      logf = a;
    } else {
      return usage_error("replay: more than one log given", kReplayHelp);
    }
  }
  if (logf.empty()) return usage_error("replay: no event log given", kReplayHelp);
  if (verify + from_log + (robot >= 0) != 1)
    return usage_error("replay: give exactly one of --verify, --network-from-log and --robot I", kReplayHelp);
  if (robot >= 0) {
    if (!out.overrides.empty() || !out.summary.empty() || !out.db.empty())
      return usage_error("replay --robot takes no --set, --summary or --db", kReplayHelp);
    return dmpc::app::replay_robot(logf, robot, std::cout);
  }
  if (verify) {
    if (!out.overrides.empty() || !out.summary.empty() || !out.db.empty())
      return usage_error("replay --verify takes no --set, --summary or --db", kReplayHelp);
    return dmpc::app::verify_log(logf, std::cout);
  }
  if (!out.db.empty() && out.db == logf) return usage_error("replay: --db must not be the log being replayed", kReplayHelp);
  const dmpc::app::RecordedNetwork recorded(logf);
  const dmpc::app::RunConfig rc = dmpc::app::stored_scenario(logf, out.overrides);
  return execute(rc, out, &recorded);
}

// The arguments of a command that reads one input and writes a directory (export,
// report): -h, the directory option, the input. Returns -1 when they parse, or else the
// exit status (0 after -h).
struct InputAndDir {
  const char* cmd;
  std::vector<std::string> dir_options;  // the first one is named in the error
  const char* input;                     // "log": "more than one log given"
  const char* missing;                   // "event log": "no event log given"
  const char* help;
};
int parse_input_and_dir(int argc, char** argv, const InputAndDir& spec, std::string& input, std::string& dir) {
  const std::string cmd = spec.cmd;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      std::fputs(spec.help, stdout);
      return 0;
    } else if (std::find(spec.dir_options.begin(), spec.dir_options.end(), a) != spec.dir_options.end()) {
      if (i + 1 >= argc) return usage_error(a + " needs a directory", spec.help);
      dir = argv[++i];
    } else if (!a.empty() && a[0] == '-') {
      return usage_error(cmd + ": unknown option '" + a + "'", spec.help);
    } else if (input.empty()) {
      input = a;
    } else {
      return usage_error(cmd + ": more than one " + spec.input + " given", spec.help);
    }
  }
  if (input.empty()) return usage_error(cmd + ": no " + spec.missing + " given", spec.help);
  if (dir.empty()) return usage_error(cmd + ": no output directory (" + spec.dir_options.front() + " DIR)", spec.help);
  return -1;
}

int cmd_export(int argc, char** argv) {
  std::string logf, dir;
  if (const int rc = parse_input_and_dir(argc, argv, {"export", {"--csv"}, "log", "event log", kExportHelp}, logf, dir); rc >= 0)
    return rc;
  dmpc::app::export_csv(logf, dir, std::cout);
  return 0;
}

std::string self_binary() {
  std::error_code ec;
  const auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("cannot find the dmpcsim binary (/proc/self/exe): " + ec.message());
  return p.string();
}

unsigned parse_count(const std::string& opt, const std::string& v, const char* help) {
  if (v.empty() || v.find_first_not_of("0123456789") != std::string::npos || v.size() > 6 || std::stoul(v) == 0)
    throw std::invalid_argument(opt + ": '" + v + "' is not a positive integer\n\n" + help);
  return static_cast<unsigned>(std::stoul(v));
}

int cmd_sweep(int argc, char** argv) {
  std::string file;
  dmpc::app::SweepOptions opt;
  opt.jobs = std::max(1u, std::thread::hardware_concurrency());
  bool quiet = false, jobs_given = false;
  unsigned slurm = 0;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value\n\n" + kSweepHelp);
      return argv[++i];
    };
    if (a == "-h" || a == "--help") {
      std::fputs(kSweepHelp, stdout);
      return 0;
    } else if (a == "--out" || a == "-o") {
      opt.out_dir = value();
    } else if (a == "-j" || a == "--jobs") {
      opt.jobs = parse_count(a, value(), kSweepHelp);
      jobs_given = true;
    } else if (a.rfind("-j", 0) == 0 && a.size() > 2 && a[2] != '-') {
      opt.jobs = parse_count("-j", a.substr(2), kSweepHelp);
      jobs_given = true;
    } else if (a == "--shard") {
      opt.shard = dmpc::app::parse_shard(value());
    } else if (a == "--db") {
      opt.keep_logs = true;
    } else if (a == "--retry-failed") {
      opt.retry_failed = true;
    } else if (a == "--emit-slurm") {
      slurm = parse_count(a, value(), kSweepHelp);
    } else if (a == "--quiet" || a == "-q") {
      quiet = true;
    } else if (!a.empty() && a[0] == '-') {
      return usage_error("sweep: unknown option '" + a + "'", kSweepHelp);
    } else if (file.empty()) {
      file = a;
    } else {
      return usage_error("sweep: more than one sweep file given", kSweepHelp);
    }
  }
  if (file.empty()) return usage_error("sweep: no sweep file given", kSweepHelp);
  if (opt.out_dir.empty()) return usage_error("sweep: no output directory (--out DIR)", kSweepHelp);
  const dmpc::app::SweepPlan plan = dmpc::app::load_sweep(file);
  opt.dmpcsim = self_binary();
  if (slurm) {
    const auto paths = dmpc::app::write_slurm(plan, file, opt.out_dir, slurm, opt.dmpcsim, jobs_given ? opt.jobs : 1);
    std::printf("wrote %s and %s (%zu runs in %u shards). Submit with:\n  jid=$(sbatch --parsable %s)\n  sbatch "
                "--dependency=afterok:$jid %s\n",
                paths[0].c_str(), paths[1].c_str(), plan.runs.size(), slurm, paths[0].c_str(), paths[1].c_str());
    return 0;
  }
  // Without SA_RESTART, so that a signal to this process alone (kill, a batch system)
  // interrupts its wait for the runs at once rather than when the next run ends.
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  opt.progress = !quiet && ::isatty(STDERR_FILENO);
  opt.should_stop = [] { return g_interrupted != 0; };
  const auto t0 = std::chrono::steady_clock::now();
  const dmpc::app::SweepReport rep = dmpc::app::run_sweep(plan, opt);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!quiet || rep.interrupted) {
    std::printf("sweep %s: %zu runs in this %s (%zu combinations x %zu seeds in all); %zu already done, %zu ran, %zu failed, "
                "%zu not run; %.1f s on %u workers\n  results: %s/results.sqlite, %s/results.csv\n",
                plan.name.c_str(), rep.planned, opt.shard.count > 1 ? "shard" : "sweep", plan.combinations, plan.seeds.size(),
                rep.skipped, rep.ran, rep.failed, rep.pending, wall, opt.jobs, opt.out_dir.c_str(), opt.out_dir.c_str());
    if (rep.failed) std::printf("  failed runs: see the status and error columns, and runs/rNNNNN/error.txt\n");
  }
  if (rep.interrupted) {
    std::fprintf(stderr, "dmpcsim: sweep interrupted; run the same command again to resume\n");
    return 130;
  }
  return 0;
}

int cmd_merge(int argc, char** argv) {
  std::vector<std::string> dirs;
  std::string out;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      std::fputs(kMergeHelp, stdout);
      return 0;
    } else if (a == "--out" || a == "-o") {
      if (i + 1 >= argc) return usage_error("--out needs a directory", kMergeHelp);
      out = argv[++i];
    } else if (!a.empty() && a[0] == '-') {
      return usage_error("merge: unknown option '" + a + "'", kMergeHelp);
    } else {
      dirs.push_back(a);
    }
  }
  if (dirs.empty()) return usage_error("merge: no sweep directories given", kMergeHelp);
  if (out.empty()) return usage_error("merge: no output directory (--out DIR)", kMergeHelp);
  const std::size_t missing = dmpc::app::merge_sweeps(dirs, out);
  const dmpc::app::SweepPlan plan = dmpc::app::stored_plan(out);
  std::printf("merged %zu directories into %s: %zu of %zu runs present\n  results: %s/results.sqlite, %s/results.csv\n",
              dirs.size(), out.c_str(), plan.runs.size() - missing, plan.runs.size(), out.c_str(), out.c_str());
  if (missing) {
    std::fprintf(stderr, "dmpcsim: merge: %zu runs of the sweep are in none of the inputs (run their shards to the end)\n", missing);
    return 1;
  }
  return 0;
}

int cmd_report(int argc, char** argv) {
  std::string path, out;
  if (const int rc = parse_input_and_dir(argc, argv, {"report", {"-o", "--out"}, "input", "run log or sweep directory", kReportHelp},
                                         path, out);
      rc >= 0)
    return rc;
  if (!std::filesystem::exists(path)) throw std::invalid_argument("report: " + path + ": no such file or directory");
  std::string python = std::getenv("DMPC_PYTHON") ? std::getenv("DMPC_PYTHON") : "";
  if (python.empty()) python = std::filesystem::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
  const std::string script = std::string(DMPC_SOURCE_DIR) + "/analysis/report.py";
  std::vector<std::string> args{python, script, path, "-o", out};
  std::vector<char*> av;
  for (auto& s : args) av.push_back(s.data());
  av.push_back(nullptr);
  std::fflush(stdout);
  ::execvp(python.c_str(), av.data());
  throw std::runtime_error("report: cannot run " + python + ": " + std::strerror(errno));
}

}  // namespace

int main(int argc, char** argv) {
  // Our errors name file, line and field themselves; protobuf's log lines would repeat them.
  google::protobuf::SetLogHandler(nullptr);
  if (argc < 2) {
    std::fputs(kMainHelp, stderr);
    return 2;
  }
  const std::string cmd = argv[1];
  try {
    if (cmd == "-h" || cmd == "--help" || cmd == "help") {
      std::fputs(kMainHelp, stdout);
      return 0;
    }
    if (cmd == "run") return cmd_run(argc - 2, argv + 2);
    if (cmd == "replay") return cmd_replay(argc - 2, argv + 2);
    if (cmd == "export") return cmd_export(argc - 2, argv + 2);
    if (cmd == "sweep") return cmd_sweep(argc - 2, argv + 2);
    if (cmd == "merge") return cmd_merge(argc - 2, argv + 2);
    if (cmd == "report") return cmd_report(argc - 2, argv + 2);
    return usage_error("unknown command '" + cmd + "'", kMainHelp);
  } catch (const dmpc::app::ScenarioError& e) {
    std::fprintf(stderr, "dmpcsim: %s\n", e.what());
    return 2;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "dmpcsim: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dmpcsim: error: %s\n", e.what());
    return 1;
  }
}
