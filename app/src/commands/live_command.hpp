#pragma once
// What the live command's files share: its arguments, the loaded live run and the live
// runtime for execute() (commands/live.cpp), and --spawn (commands/live_spawn.cpp).
#include <cstdint>
#include <functional>
#include <string>

#include "dmpc/scenario/scenario_live.hpp"
#include "run_outputs.hpp"

namespace dmpc::cli {

struct LiveArgs {
  std::string scenario, seed, time_scale;
  int robot = -1;          // --robot I: only robot I in this process
  bool spawn = false;      // --spawn: one child process per robot, their logs merged
  bool allow_lag = false;  // --allow-lag: a run that did not keep time warns instead of failing
  std::string start_at;    // --start-at NS: steady-clock start shared by a team's processes
  std::string part;        // --part PREFIX: write PREFIX.records (spool) and PREFIX.part (for --spawn)
  RunOutputs out;
};

// The scenario as the live run drives it (overrides, seed, time scale, checks applied).
struct LiveSetup {
  study::RunConfig rc;
  study::LiveSection section;
  std::vector<std::string> notes;  // the live section's changes to the scenario, said (Runtime::notes)
};
LiveSetup load_live(const LiveArgs& a);

// A live runtime that `run` drives (one process: every robot, or a.robot only; --spawn:
// the team's processes), with the setup's notes to say once the outputs are checked.
Runtime live_runtime(const LiveSetup& s, std::function<RuntimeResult(const study::RunOptions&)> run);

// What a live run found about keeping time (live::assess): its warnings, and a failure
// if its lag went beyond the limit.
struct LiveVerdict {
  std::vector<std::string> warnings;
  std::string failure;
};
// After execute(): says the warnings on stderr; a run that went beyond the limit fails
// (exit 1) with the failure, its outputs written as for any run, unless `allow_lag`
// (then the failure is one more warning). Other statuses pass.
int live_verdict(int status, const LiveVerdict& v, bool allow_lag);

// --spawn: starts one `dmpcsim live --robot i` per robot, waits for them (stopping them
// on SIGINT or when one fails: no child outlives the command) and merges their records
// and results into one run, which execute() writes as a live run of one process would.
int spawn_team(const LiveArgs& a);

}  // namespace dmpc::cli
