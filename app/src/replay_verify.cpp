// Verification of a log by re-execution (replay --verify).
#include <filesystem>
#include <ostream>
#include <unistd.h>

#include "dmpc/app/replay.hpp"
#include "log_file.hpp"

namespace dmpc::app {

using eventlog::Database;
using eventlog::Statement;

namespace {

// Columns compared per table (measured wall-clock columns are not reproducible).
const std::vector<std::pair<std::string, std::string>> kCompared{
    {"events", "seq, t_ns, kind, robot, peer, a, b, c, d, detail, v0, v1, v2, v3, v4, v5"},  // the view: every record, in order
    {"messages", "event_seq, t_ns, id, kind, src, dst, cycle, iteration, t_sent_ns, t_recv_ns, size_bytes, fate, delay_s, payload"},
    {"states", "t_ns, robot, x_m, y_m, theta1, theta2, phi, event_seq"},
    {"admm", "cycle, iteration, robot, t_ns, primal_residual, dual_residual, cost, status, solver_iterations, event_seq"},
};

std::string row_text(const Statement& s) {
  std::string o;
  for (int i = 0; i < s.columns(); ++i) o += (i ? ", " : "") + s.column_name(i) + "=" + s.describe(i);
  return o;
}

}  // namespace

int verify_log(const std::string& db_path, std::ostream& out) {
  const auto log = open_log(db_path);
  Database& logged = log->db;
  const RunConfig rc = log->config();
  const bool prefix = log->status != "finished";

  const std::string tmp = (std::filesystem::temp_directory_path() / ("dmpcsim-verify-" + std::to_string(::getpid()) + ".sqlite")).string();
  struct Cleanup {
    std::string p;
    ~Cleanup() {
      std::error_code ec;
      for (const char* s : {"", "-wal", "-shm"}) std::filesystem::remove(p + s, ec);
    }
  } cleanup{tmp};
  {
    eventlog::EventLogWriter w(tmp, run_info(rc));
    RunOptions opt;
    opt.extra_sink = &w;
    const RunResult r = run_scenario(rc, opt);
    w.finish("finished", "", r.fingerprint, r.events);
  }
  Database fresh(tmp, Database::Mode::read_only);
  std::uint64_t compared = 0;
  for (const auto& [table, cols] : kCompared) {
    const std::string order = table == "events" ? " ORDER BY seq" : " ORDER BY event_seq";
    Statement a(logged, "SELECT " + cols + " FROM " + table + order);
    Statement b(fresh, "SELECT " + cols + " FROM " + table + order);
    for (std::uint64_t row = 0;; ++row) {
      const bool ha = a.step();
      const bool hb = ha || !prefix ? b.step() : false;
      if (!ha && !hb) break;
      if (!ha) {
        if (prefix) break;  // an interrupted run's log is a prefix of the re-execution
        out << "first divergence in " << table << " at row " << row << ": the log ends here, the re-execution goes on:\n"
            << "  re-executed: " << row_text(b) << "\n";
        return 1;
      }
      if (!hb) {
        out << "first divergence in " << table << " at row " << row << ": the re-execution ends here, the log goes on:\n"
            << "  logged:      " << row_text(a) << "\n";
        return 1;
      }
      for (int i = 0; i < a.columns(); ++i)
        if (!a.same_column(i, b, i)) {
          out << "first divergence in " << table << " at row " << row << ", column " << a.column_name(i) << ":\n"
              << "  logged:      " << row_text(a) << "\n"
              << "  re-executed: " << row_text(b) << "\n";
          return 1;
        }
      ++compared;
    }
  }
  out << "verified: " << compared << " rows of events, messages, states and admm are identical to a re-execution"
      << (prefix ? " (the log is of a run that did not finish: compared as a prefix)" : "") << "\n";
  return 0;
}

}  // namespace dmpc::app
