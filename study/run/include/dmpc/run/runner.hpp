#pragma once
// Runs one scenario: builds the simulation, the medium and the robots, schedules the
// faults, runs to the end and gathers the results.
#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dmpc/agents/metrics.hpp"
#include "dmpc/agents/robot.hpp"
#include "dmpc/scenario/scenario.hpp"
#include "dmpc/core/simulation.hpp"
#include "dmpc/core/trace.hpp"

namespace dmpc::study {

struct RunResult {
  std::string scenario;
  std::uint64_t seed = 0;
  int robots = 0;
  double sim_time_s = 0;  // simulated time reached, at most the duration
  double drain_s = 0;     // simulated time after the duration that the messages in flight took
  bool interrupted = false;  // stopped early (RunOptions::should_stop)
  double wall_s = 0;
  agents::RunMetrics metrics;
  netsim::MediumStats messages;
  struct Stat {
    double mean = 0, p99 = 0, max = 0;
  };
  Stat primal, dual;          // final residuals per robot and cycle
  double iterations_mean = 0; // ADMM iterations completed per robot and cycle
  std::uint64_t solves = 0, solve_failures = 0;
  Stat solve_s;
  std::uint64_t stale_messages = 0;
  std::uint64_t future_messages = 0;  // dropped by a robot's bounded inbox (msg.future)
  // How cycles' iterations ended (cycle.end), per robot in robot order and summed.
  struct CycleEnds {
    std::uint64_t n_max = 0, solve_overrun = 0, window_exhausted = 0, crashed = 0, converged = 0;
  };
  std::vector<CycleEnds> robot_cycle_ends;
  CycleEnds cycle_ends;
  // ADMM: n_max, and stopping on residuals (docs/ADMM.md): whether it was on, the
  // iterations that the cycles which ended converged did not run, and so the messages
  // (an update and a z per iteration) not sent.
  int n_max = 0;
  bool stopping = false;
  std::uint64_t iterations_skipped = 0;
  std::uint64_t messages_not_sent() const { return 2 * iterations_skipped; }
  // Per robot-cycle with an iteration: the final primal residual, for the diagnostics
  // (consensus_diagnostics).
  std::vector<double> final_primal;
  std::uint64_t events = 0;
  std::uint64_t trace_records = 0;
  std::uint64_t imposed_fates = 0;  // decisions taken from a recorded network
  // The shared wireless channel's figures (absent on the ideal channel).
  struct Channel {
    std::string mac, phy;
    netsim::RadioStats stats;
    double interference_radius_m = 0;
  };
  std::optional<Channel> channel;
  std::string fingerprint;
  std::vector<std::string> warnings;  // the scenario's warnings (from the run configuration), then the run's diagnostics
  std::vector<std::string> diagnostics;  // the run's own warnings (consensus_diagnostics), also in `warnings`
  std::vector<agents::StateRecord> states;  // by time, then robot (empty unless kept: RunOptions)
  // The box of every state's position (x0 > x1 if there is none): the field grid's extent,
  // known whether or not the states are kept.
  struct Box {
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  } extent;
};

struct RunOptions {
  TraceSink* extra_sink = nullptr;  // also receives every trace record
  // Called about every simulated second with (sim time, duration); for progress bars.
  std::function<void(double, double)> progress;
  // Polled between simulated seconds; returning true stops the run early (SIGINT).
  std::function<bool()> should_stop;
  // Recorded fates to impose (replay --network-from-log), or nullptr.
  const netsim::FateOracle* oracle = nullptr;
  // Threads for the robots' solves (--threads); the event stream is the same for any value.
  unsigned threads = 1;
  // Whether RunResult::states is filled (every robot's state at every step: 56 bytes a
  // robot-step, 0.34 GB for 10 000 robots over 60 s). The metrics do not need it.
  bool keep_states = true;
};

RunResult run_scenario(const RunConfig& rc, const RunOptions& opt = {});
// The shared wireless channel's figures of a medium (nullopt on the ideal channel).
std::optional<RunResult::Channel> channel_figures(const netsim::Medium& medium);

// What both runtimes (run_scenario and the live mode) gather from their robots after a run.
using Robots = std::vector<std::unique_ptr<agents::Robot>>;
// Mean, nearest-rank p99 and max of `v`.
RunResult::Stat stats_of(std::vector<double> v);
// The states of all robots and, if every robot has all of them, the run metrics
// (res.robots must be set).
void gather_states(RunResult& res, const Robots& robots, const RunConfig& rc, bool keep_states = true);
// The same from each robot's states, in robot order (robots of several processes).
void gather_states(RunResult& res, const std::vector<const std::vector<agents::StateRecord>*>& per_robot, const RunConfig& rc,
                   bool keep_states = true);
// Residuals, iterations, solves, stale and future messages over robots and cycles.
void gather_robot_stats(RunResult& res, const Robots& robots);
void gather_robot_stats(RunResult& res, const std::vector<const agents::RobotStats*>& stats);
// Everything but the network's figures (res.messages, res.imposed_fates): the run's
// identity, its robots' states and statistics, and the engine's and fingerprint's counts,
// with the wall time since wall0.
void gather_run(RunResult& res, const Simulation& sim, const FingerprintSink& fp, const Robots& robots, const RunConfig& rc,
                std::chrono::steady_clock::time_point wall0, bool keep_states = true);

// The diagnostics of a finished run (docs/ADMM.md, "Diagnostics"): warnings when the
// consensus was not met. Appended by gather_run to res.diagnostics and res.warnings.
std::vector<std::string> consensus_diagnostics(const RunResult& res, const RunConfig& rc);

// The run summary (JSON, text): dmpc/run/summary.hpp.

// Writes `content` to `path` atomically (temporary file + rename): readers see the old
// file or the whole new one, never half. Throws std::runtime_error naming the file.
void write_file_atomic(const std::string& path, const std::string& content);
// Creates the output directory `dir` (and its parents) if needed; throws
// std::invalid_argument (exit status 2) "WHAT DIR: ..." if it exists and is not a
// directory, or cannot be created.
void create_output_dir(const std::string& dir, const std::string& what);

}  // namespace dmpc::study
