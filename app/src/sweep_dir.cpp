#include "sweep_dir.hpp"

#include <cctype>
#include <charconv>
#include <cstdio>

#include "dmpc/app/runner.hpp"
#include "dmpc/app/summary.hpp"

namespace dmpc::app::sweep_dir {

namespace fs = std::filesystem;

std::string run_dir_name(std::size_t index) {
  char b[32];
  std::snprintf(b, sizeof b, "r%05zu", index);
  return b;
}

RunState run_state(const fs::path& rd, const std::string& scenario_text) {
  const fs::path sc = rd / "scenario.textproto";
  if (!fs::exists(sc)) return RunState::none;
  if (read_text_file(sc.string(), "run scenario") != scenario_text) return RunState::none;  // another version of the sweep
  if (fs::exists(rd / "summary.json")) {
    // A summary that does not parse (a damaged file) is no result: the run is run again.
    const std::string f = (rd / "summary.json").string();
    try {
      parse_summary_json(read_text_file(f, "run summary"), f);
    } catch (const std::exception&) {
      return RunState::damaged;
    }
    return RunState::ok;
  }
  if (fs::exists(rd / "error.txt")) return RunState::failed;
  return RunState::none;
}

void write_plan_files(const SweepPlan& plan, const std::string& dir) {
  create_output_dir(dir, "--out");
  create_output_dir((fs::path(dir) / "runs").string(), "--out");
  const std::string s = (fs::path(dir) / "sweep.textproto").string();
  const std::string b = (fs::path(dir) / "base.textproto").string();
  if (fs::exists(s) && fs::exists(b)) {
    const bool same = read_text_file(s, "sweep file") == plan.sweep_text && read_text_file(b, "scenario file") == plan.base_text;
    if (same) return;
    std::fprintf(stderr, "dmpcsim sweep: warning: %s holds another version of this sweep; runs whose scenario changed will run again\n",
                 dir.c_str());
  }
  write_file_atomic(s, plan.sweep_text);
  write_file_atomic(b, plan.base_text);
  write_file_atomic((fs::path(dir) / "sources.txt").string(), plan.source + "\n" + plan.base_source + "\n");
}

std::string column_name(const std::string& path) {
  std::string o;
  for (char c : path) o += (std::isalnum(static_cast<unsigned char>(c)) ? c : '_');
  return o;
}

bool parse_number(const std::string& s, double& out) {
  if (s.empty()) return false;
  const char* end = s.data() + s.size();
  const auto r = std::from_chars(s.data(), end, out);
  return r.ec == std::errc() && r.ptr == end;
}

}  // namespace dmpc::app::sweep_dir
