#pragma once
// What `run` and `replay --network-from-log` share: the scenario overrides, the outputs of
// a run (summary, event log, terminal) and running a loaded scenario with them.
#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "dmpc/run/runner.hpp"
#include "dmpc/scenario/scenario.hpp"
#include "dmpc/run/summary.hpp"
#include "dmpc/eventlog/writer.hpp"

namespace dmpc::cli {

struct RunOutputs {
  std::vector<std::string> sets;  // --set PATH=VALUE, in order
  std::string summary, db;
  std::string db_level;      // --db-level: full (if not given), states or summary (docs/EVENTLOG.md)
  bool quiet = false;
  bool allow_large = false;  // --allow-large: lift the scenario limits (docs/SCENARIOS.md)
  bool force = false;        // --force: --db may replace a regular file that is not a dmpcsim log
  std::vector<std::string> inputs;  // files the command reads (the scenario, a log): never --db
  std::string cmd = "dmpcsim run";  // names the command in messages
  unsigned threads = 1;             // --threads: cores for the robots' solves
  std::string origin = "run";       // run.origin of the log: run, network-from-log or live
  bool say_interrupted = true;      // false: a child of live --spawn, whose parent says it once
  std::vector<study::Override> overrides() const;
  study::LoadOptions load_options() const;
  // The run metadata of the --db log, at the --db-level.
  eventlog::RunInfo log_info(const study::RunConfig& rc) const;
};

// Declares --set, --allow-large, --summary, --db, --db-level, --force and --quiet on `sub`.
void add_run_outputs(CLI::App& sub, RunOutputs& o);

// Declares --threads N on `sub` (run, replay): the same event stream for every N.
void add_threads_option(CLI::App& sub, unsigned& threads);

// What a runtime gives back: the run, and what only it adds to the outputs.
struct RuntimeResult {
  study::RunResult run;
  summary::Summary summary;  // the summary to write: the run's, and the runtime's own figures
  std::string text;          // printed after the text summary
  // The wall-clock time of virtual time 0, if not the log's creation (live: run.started_at).
  std::optional<std::chrono::system_clock::time_point> started_at;
};
// A runtime that execute() drives: `run` runs the scenario with the options (the log as
// extra sink, progress, stop on SIGINT); `progress` names its time in the progress bar.
struct Runtime {
  const char* progress = "simulated";
  std::function<RuntimeResult(const study::RunOptions&)> run;
  // Printed as "note:" lines once the outputs are checked, before the warnings (live: the
  // live section's changes to the scenario), so that no note precedes a usage error.
  std::vector<std::string> notes;
};

// Runs `rc` with the outputs under `runtime` (virtual time: run_scenario; live mode:
// commands/live.cpp). Returns the exit status (0, or 130 when interrupted).
int execute(const study::RunConfig& rc, const RunOutputs& out, const Runtime& runtime);
// The same in virtual time; `oracle`: recorded fates to impose, or nullptr.
int execute(const study::RunConfig& rc, const RunOutputs& out, const netsim::FateOracle* oracle);

// Throws (exit status 2) unless --db may be written: not one of the inputs, a path that
// eventlog::check_replaceable accepts (with --force: any regular file), in a directory that
// exists and is writable (the log's -wal and -shm files go beside it), and no --db-level
// without --db. Only reads.
void check_db_path(const RunOutputs& out);
// Throws (exit status 2) unless --summary may be written after the run: not the --db log,
// not an input, not a directory, link, device or SQLite file, and in a writable
// directory. "-" (standard output) always may. Only reads.
void check_summary_path(const RunOutputs& out);

}  // namespace dmpc::cli
