#pragma once
// The layout of a sweep directory (dmpc/sweep/sweep.hpp describes it), shared by the pool
// that fills it, the results that read it and the merge that combines several.
#include <filesystem>
#include <string>

#include "dmpc/sweep/sweep.hpp"

namespace dmpc::study::sweep_dir {

// "r00042": the directory of run 42 under DIR/runs.
std::string run_dir_name(std::size_t index);

// Whether the file `path` of a sweep directory is there: false if absent, true if a
// regular file. Anything else is refused (ScenarioError naming it, exit status 2) before
// it is opened: a FIFO would block the read, and a directory or a loop of symbolic links
// is no result either.
bool present(const std::filesystem::path& path);

enum class RunState { ok, failed, none, damaged };
// A run directory's state; `none` also when it holds another scenario (another version
// of the sweep), so that such a run runs again; `damaged`: its summary.json does not parse
// (no result: it runs again, as `none`).
RunState run_state(const std::filesystem::path& run_dir, const std::string& scenario_text);

// Writes DIR/sweep.textproto, base.textproto and sources.txt (and DIR/runs), unless DIR
// already holds this sweep; warns on stderr when it held another version.
void write_plan_files(const SweepPlan& plan, const std::string& dir);

// `path` with every character that is not a letter or digit replaced by '_'.
std::string column_name(const std::string& path);

// The whole of `s` as a number.
bool parse_number(const std::string& s, double& out);

}  // namespace dmpc::study::sweep_dir
