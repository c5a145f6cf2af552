// dmpcsim: the command. The only target that sees every module.
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <string>
#include <vector>

#include <google/protobuf/stubs/logging.h>

#include "dmpc/app/runner.hpp"

namespace {

volatile std::sig_atomic_t g_interrupted = 0;
void on_signal(int) { g_interrupted = 1; }

constexpr const char* kMainHelp = R"(dmpcsim - distributed MPC of robot teams over a simulated network

usage: dmpcsim <command> [options]

commands:
  run SCENARIO     run one scenario file (text-format dmpc.scenario.Scenario)

  dmpcsim <command> --help   describes the command's options.

Exit status: 0 success, 1 run-time failure, 2 bad input or usage, 130 interrupted.
)";

constexpr const char* kRunHelp = R"(usage: dmpcsim run SCENARIO [--seed N] [--set PATH=VALUE]... [--summary FILE] [--quiet]

Runs the scenario in virtual time and prints a summary. The run is deterministic: the
same scenario and seed give the same event stream and fingerprint.

options:
  --seed N            overrides the scenario's seed (every random draw derives from it)
  --set PATH=VALUE    overrides one scenario field, e.g. --set network.loss.p=0.2,
                      --set admm.n_max=3, --set curve.params.a=0.05,
                      --set faults[0].t_s=12, --set 'network.loss={model: "bernoulli" p: 0.1}'.
                      Repeatable; applied in order.
  --summary FILE      writes the JSON summary to FILE (atomically: all or nothing)
  --quiet             no progress bar and no text summary
  -h, --help          this text

The progress bar (stderr) shows simulated time, speed and ETA; it is off when stderr is
not a terminal or with --quiet. Field names of the JSON summary: docs/SUMMARY.md.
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

int cmd_run(int argc, char** argv) {
  std::string scenario, summary;
  std::vector<dmpc::app::Override> overrides;
  std::uint64_t seed = 0;
  bool have_seed = false, quiet = false;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* opt) -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(std::string(opt) + " needs a value");
      return argv[++i];
    };
    if (a == "-h" || a == "--help") {
      std::fputs(kRunHelp, stdout);
      return 0;
    } else if (a == "--seed") {
      const std::string v = value("--seed");
      char* end = nullptr;
      errno = 0;
      seed = std::strtoull(v.c_str(), &end, 10);
      if (v.empty() || *end || errno || v[0] == '-') return usage_error("--seed: '" + v + "' is not a non-negative integer", kRunHelp);
      have_seed = true;
    } else if (a == "--set") {
      overrides.push_back(dmpc::app::parse_override(value("--set")));
    } else if (a.rfind("--set=", 0) == 0) {
      overrides.push_back(dmpc::app::parse_override(a.substr(6)));
    } else if (a == "--summary") {
      summary = value("--summary");
    } else if (a == "--quiet" || a == "-q") {
      quiet = true;
    } else if (!a.empty() && a[0] == '-') {
      return usage_error("run: unknown option '" + a + "'", kRunHelp);
    } else if (scenario.empty()) {
      scenario = a;
    } else {
      return usage_error("run: more than one scenario given ('" + scenario + "', '" + a + "')", kRunHelp);
    }
  }
  if (scenario.empty()) return usage_error("run: no scenario file given", kRunHelp);

  const dmpc::app::RunConfig rc = dmpc::app::load_scenario(scenario, overrides, have_seed ? &seed : nullptr);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  Progress bar(!quiet && ::isatty(STDERR_FILENO));
  dmpc::app::RunOptions opt;
  opt.progress = [&bar](double t, double T) { bar(t, T); };
  opt.should_stop = [] { return g_interrupted != 0; };
  const dmpc::app::RunResult res = dmpc::app::run_scenario(rc, opt);
  bar.done();
  if (g_interrupted) {
    std::fprintf(stderr, "dmpcsim: interrupted at t = %.1f s; no summary written\n", res.sim_time_s);
    return 130;
  }
  if (!summary.empty()) dmpc::app::write_file_atomic(summary, dmpc::app::summary_json(res));
  if (!quiet) std::fputs(dmpc::app::summary_text(res).c_str(), stdout);
  return 0;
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
