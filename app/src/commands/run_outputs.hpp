#pragma once
// What `run` and `replay --network-from-log` share: the scenario overrides, the outputs of
// a run (summary, event log, terminal) and running a loaded scenario with them.
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "dmpc/app/scenario.hpp"

namespace dmpc::cli {

struct RunOutputs {
  std::vector<std::string> sets;  // --set PATH=VALUE, in order
  std::string summary, db;
  bool quiet = false;
  bool allow_large = false;  // --allow-large: lift the scenario limits (docs/SCENARIOS.md)
  bool force = false;        // --force: --db may replace a regular file that is not a dmpcsim log
  std::vector<std::string> inputs;  // files the command reads (the scenario, a log): never --db
  std::string cmd = "dmpcsim run";  // names the command in messages
  unsigned threads = 1;             // --threads: cores for the robots' solves
  std::vector<app::Override> overrides() const;
  app::LoadOptions load_options() const;
};

// Declares --set, --allow-large, --summary, --db, --force and --quiet on `sub`.
void add_run_outputs(CLI::App& sub, RunOutputs& o);

// Declares --threads N on `sub` (run, replay): the same event stream for every N.
void add_threads_option(CLI::App& sub, unsigned& threads);

// Runs `rc` with the outputs; `oracle`: recorded fates to impose, or nullptr. Returns the
// exit status (0, or 130 when interrupted).
int execute(const app::RunConfig& rc, const RunOutputs& out, const netsim::FateOracle* oracle);

// Throws (exit status 2) unless --db may be written: not one of the inputs, and a path
// that eventlog::check_replaceable accepts (with --force: any regular file). Only reads.
void check_db_path(const RunOutputs& out);

}  // namespace dmpc::cli
