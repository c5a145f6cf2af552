// dmpcsim report: plots and an index.html for a run log or a sweep (analysis/report.py).
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>

#include "command.hpp"

namespace dmpc::cli {

namespace {

constexpr const char* kReportHelp = R"(
Writes plots (PNG and SVG) and an index.html that shows them with a summary table, for
PATH a run's event log (run.sqlite, from dmpcsim run --db) or a sweep directory (or its
results.sqlite). Runs analysis/report.py with Debian's python3 and matplotlib (set
DMPC_PYTHON to use another interpreter).

For a run log it also writes DIR/replay.html, an interactive replay of the run (robots,
the communication graph with each cycle's message fates, collisions, a timeline by
cycle and ADMM iteration, a robot panel and a sequence chart): one self-contained file
that opens from file:// with no network (docs/VIEWER.md). It keeps every message while
the page stays under 5 MB and aggregates per cycle and edge above that; the environment
variables DMPC_REPLAY_MODE (auto, detail, aggregated) and DMPC_REPLAY_BUDGET_MB change that.

examples:
  dmpcsim run scenarios/paper.textproto --set duration_s=3 --db report.sqlite --quiet
  dmpcsim report report.sqlite -o report_run

Exit status: 0 ok, 2 bad usage or bad input (no such PATH, a PATH that is neither a run
log nor sweep results, a bad DMPC_REPLAY_* value, an output that cannot be a directory:
nothing is written), 1 the report failed while being written (DIR is left as it was).
)";

struct ReportArgs {
  std::string path, out;
};

[[noreturn]] void report_main(const ReportArgs& a) {
  if (!std::filesystem::exists(a.path)) throw std::invalid_argument(a.path + ": no such file or directory");
  std::string python = std::getenv("DMPC_PYTHON") ? std::getenv("DMPC_PYTHON") : "";
  if (python.empty()) python = std::filesystem::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
  const std::string script = std::string(DMPC_SOURCE_DIR) + "/analysis/report.py";
  std::vector<std::string> args{python, script, "-o", a.out, "--", a.path};  // a PATH may begin with '-'
  std::vector<char*> av;
  for (auto& s : args) av.push_back(s.data());
  av.push_back(nullptr);
  std::fflush(stdout);
  ::execvp(python.c_str(), av.data());
  throw std::runtime_error("cannot run " + python + ": " + std::strerror(errno));
}

}  // namespace

Runner add_report_command(CLI::App& root) {
  auto a = std::make_shared<ReportArgs>();
  CLI::App* sub = root.add_subcommand("report", "plots and an index.html for a run log or a sweep directory");
  sub->add_option("PATH", a->path, "a run's event log or a sweep directory")->required();
  sub->add_option("-o,--out", a->out, "the report directory (created if needed)")->type_name("DIR")->required();
  sub->footer(kReportHelp);
  return [a]() -> int { report_main(*a); };
}

}  // namespace dmpc::cli
