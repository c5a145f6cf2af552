// Merging the directories of a sweep's shards into one (dmpcsim merge).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "dmpc/run/runner.hpp"
#include "dmpc/sweep/sweep.hpp"
#include "sweep_dir.hpp"

namespace dmpc::study {

namespace fs = std::filesystem;
using sweep_dir::run_dir_name;
using sweep_dir::RunState;

namespace {

// The plan stored in the sweep directory `dir`. Its files are copies: their errors name
// the copy in `dir` (the one to mend or remove), not the original sweep file they were
// copied from (sources.txt), which may be fine or long gone.
SweepPlan plan_in(const std::string& dir) {
  for (const char* f : {"sweep.textproto", "base.textproto", "sources.txt"}) (void)sweep_dir::present(fs::path(dir) / f);  // before any open
  try {
    return stored_plan(dir);
  } catch (const ScenarioError& e) {
    std::string msg = e.what();
    std::ifstream names(fs::path(dir) / "sources.txt");
    std::string source[2];
    std::getline(names, source[0]) && std::getline(names, source[1]);
    const std::string copy[2] = {(fs::path(dir) / "sweep.textproto").string(), (fs::path(dir) / "base.textproto").string()};
    for (int i = 0; i < 2; ++i)
      if (!source[i].empty() && msg.rfind(source[i], 0) == 0) {
        msg = copy[i] + msg.substr(source[i].size()) + " (" + copy[i] + ": the sweep directory's copy of " + source[i] + ")";
        break;
      }
    throw ScenarioError(msg);
  }
}

}  // namespace

std::size_t merge_sweeps(const std::vector<std::string>& dirs, const std::string& out) {
  if (dirs.empty()) throw std::invalid_argument("merge: no sweep directories given");
  const SweepPlan plan = plan_in(dirs.front());
  for (std::size_t i = 1; i < dirs.size(); ++i) {
    const SweepPlan other = plan_in(dirs[i]);
    if (other.sweep_text != plan.sweep_text || other.base_text != plan.base_text)
      throw ScenarioError(dirs[i] + ": holds another sweep than " + dirs.front() + " (sweep.textproto or base.textproto differ)");
  }
  for (const auto& d : dirs)
    if (fs::exists(out) && fs::equivalent(d, out)) throw std::invalid_argument("merge: --out must not be one of the inputs");
  sweep_dir::write_plan_files(plan, out);
  const fs::path runs = fs::path(out) / "runs";
  for (const PlannedRun& r : plan.runs) {
    const std::string name = run_dir_name(r.index);
    for (const auto& d : dirs) {
      const fs::path src = fs::path(d) / "runs" / name;
      const RunState st = sweep_dir::run_state(src, r.scenario_text);
      if (st == RunState::damaged)
        std::fprintf(stderr, "dmpcsim merge: warning: %s is not a run summary (damaged?): that run is left out; run its "
                             "shard again to redo it\n", (src / "summary.json").c_str());
      if (st == RunState::none || st == RunState::damaged) continue;
      const fs::path dst = runs / name;
      std::error_code ec;
      fs::remove_all(dst, ec);
      fs::copy(src, dst, fs::copy_options::recursive);
      if (st == RunState::ok) break;  // a finished run beats a failed one in a later input
    }
  }
  return aggregate_sweep(plan, out);
}

}  // namespace dmpc::study
