#pragma once
// Sweeps: many runs of one base scenario over a grid of parameter values and seeds
// (proto/sweep.proto, docs/SWEEPS.md).
//
// A sweep directory holds
//   sweep.textproto, base.textproto   the sweep and its base scenario, as given
//   sources.txt                       their original file names
//   runs/rNNNNN/                      one per planned run of this directory's share:
//       scenario.textproto            the effective scenario (seed included)
//       summary.json                  when it finished; error.txt when it failed
//       output.txt                    what the run printed; run.sqlite with --db
//   results.sqlite, results.csv       the aggregate over the runs present
// Runs execute as child processes of the dmpcsim binary, so that a crashing run cannot
// take the sweep with it.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "dmpc/scenario/scenario.hpp"

namespace dmpc::study {

struct SweepAxis {
  std::string name;   // results column
  std::string field;  // scenario field path
  std::vector<std::string> values;  // text-format values
  std::vector<std::string> labels;  // one per value (the value text unless given)
  std::string zip;    // zip group, "" if none
  std::string unit;   // for plot labels, "" if none
};

struct PlannedRun {
  std::size_t index = 0;        // 0-based, in plan order (combination-major, seed-minor)
  std::size_t combination = 0;  // 0-based
  std::uint64_t seed = 0;
  std::vector<std::size_t> value;  // per axis: index into its values
  std::string scenario_text;       // the effective scenario (validated)
};

struct SweepPlan {
  std::string name;
  std::string source;       // the sweep file's name, for messages
  std::string sweep_text;   // as given
  std::string base_source;  // the base scenario's file name
  std::string base_text;    // as given
  std::vector<SweepAxis> axes;
  std::vector<std::uint64_t> seeds;
  std::vector<std::string> metrics;  // to aggregate (validated names)
  std::size_t combinations = 0;
  std::vector<PlannedRun> runs;
};

// Reads and expands a sweep file; every run's scenario is validated up front. Errors are
// ScenarioError naming the sweep file (line, column and field where it applies), or the
// combination and the scenario field.
// `sets`: `dmpcsim sweep --set PATH=VALUE`, applied as `set:` lines after the file's own
// (the plan's sweep_text has them, marked by a comment line).
SweepPlan load_sweep(const std::string& path, const std::vector<std::string>& sets = {});
// The same from texts in memory (as stored in a sweep directory).
SweepPlan load_sweep_text(const std::string& sweep_text, const std::string& source, const std::string& base_text,
                          const std::string& base_source);

// Every aggregatable metric name (flattened summary fields, plus the derived `collided`
// and `converged`), in summary order.
const std::vector<std::string>& sweep_metric_names();

struct Shard {
  std::size_t index = 1, count = 1;  // 1-based: shard I of N takes runs with index % N == I - 1
};
Shard parse_shard(const std::string& text);  // "I/N"; throws std::invalid_argument

struct SweepOptions {
  std::string out_dir;
  std::string dmpcsim;       // the binary that runs one scenario
  unsigned jobs = 1;
  unsigned threads = 1;      // --threads of each run (the results do not depend on it)
  Shard shard;
  bool keep_logs = false;    // each run writes runs/rNNNNN/run.sqlite
  bool retry_failed = false; // re-run runs recorded as failed (default: keep them)
  bool progress = false;     // a progress bar on stderr
  std::function<bool()> should_stop;  // polled; true stops launching and interrupts runs
};

struct SweepReport {
  std::size_t planned = 0;  // runs in this shard
  std::size_t skipped = 0;  // already done (resume)
  std::size_t ran = 0, failed = 0, pending = 0;  // pending: not run (interrupted)
  bool interrupted = false;
};

// Runs the shard's runs not yet done, then writes the aggregate of the runs present.
SweepReport run_sweep(const SweepPlan& plan, const SweepOptions& opt);

// Writes results.sqlite and results.csv in `dir` from the run directories present.
// Returns the number of planned runs with no result (pending).
std::size_t aggregate_sweep(const SweepPlan& plan, const std::string& dir);

// Combines shard directories (same sweep) into `out`: copies their run directories and
// aggregates. Returns the number of runs of the plan that no input had.
std::size_t merge_sweeps(const std::vector<std::string>& dirs, const std::string& out);

// Reads the plan stored in a sweep directory.
SweepPlan stored_plan(const std::string& dir);
// The name of the sweep stored in `dir` (its sweep.textproto's name, else the stem of the
// file it came from), read without building its plan; throws ScenarioError if that file
// does not parse.
std::string stored_sweep_name(const std::string& dir);

// A path as one bash word: as it is if it holds only plain characters, else single-quoted
// (a ' inside as '\''). The Slurm scripts and their printed hints use it.
std::string shell_word(const std::string& s);

// A Slurm job-array script running `shards` shards of the sweep into DIR/shard-I (each task
// `jobs_per_task` runs at a time, each on `threads` threads), and a merge script; returns
// the paths written.
std::vector<std::string> write_slurm(const SweepPlan& plan, const std::string& sweep_file, const std::string& out_dir,
                                     std::size_t shards, const std::string& dmpcsim, unsigned jobs_per_task,
                                     unsigned threads = 1);

}  // namespace dmpc::study
