// Verification of a log by re-execution (replay --verify).
#include <cstdio>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <ostream>
#include <stdexcept>

#include "dmpc/replay/replay.hpp"
#include "dmpc/run/summary.hpp"
#include "log_file.hpp"

namespace dmpc::study {

using eventlog::Database;
using eventlog::Statement;

namespace {

// Columns compared per table (measured wall-clock columns are not reproducible).
const std::vector<std::pair<std::string, std::string>> kCompared{
    {"events", "seq, t_ns, kind, robot, peer, a, b, c, d, detail, v0, v1, v2, v3, v4, v5"},  // the view: every record, in order
    {"messages", "event_seq, t_ns, id, kind, src, dst, cycle, iteration, t_sent_ns, t_recv_ns, size_bytes, fate, delay_s, payload"},
    {"states", "t_ns, robot, x_m, y_m, theta1_m_s, theta2_m_s, phi, event_seq"},
    {"admm", "cycle, iteration, robot, t_ns, primal_residual_m_s, dual_residual_m_s, cost, status, solver_iterations, event_seq"},
    {"robots", "robot, x0_m, y0_m, radius_m"},  // written before the run: whole in a prefix too
};

std::string row_text(const Statement& s) {
  std::string o;
  for (int i = 0; i < s.columns(); ++i) o += (i ? ", " : "") + s.column_name(i) + "=" + s.describe(i);
  return o;
}

// The simulated time of the last committed record of a log (-1 if it has none): records
// are in time order, so it is the time of the last row (by its sequence number, the
// primary key) of each table, at most. An arrival's time is its send time + delay.
std::int64_t last_time_ns(Database& db) {
  std::int64_t last = -1;
  for (const char* sql : {
           "SELECT t_ns FROM records ORDER BY seq DESC LIMIT 1",
           "SELECT t_ns FROM broadcasts ORDER BY event_seq DESC LIMIT 1",
           "SELECT b.t_ns + a.delay_ns AS t_ns FROM (SELECT tx_seq, delay_ns FROM arrivals ORDER BY event_seq DESC LIMIT 1) a "
           "JOIN broadcasts b ON b.event_seq = a.tx_seq",
           "SELECT t_ns FROM states ORDER BY event_seq DESC LIMIT 1",
           "SELECT t_ns FROM admm ORDER BY event_seq DESC LIMIT 1",
       }) {
    Statement q(db, sql);
    if (q.step() && !q.is_null("t_ns")) last = std::max(last, q.get_int("t_ns"));
  }
  return last;
}

// The re-execution writes about as much as the log holds; refuse to start without room.
void check_free_space(const std::string& db_path, const std::filesystem::path& dir) {
  std::error_code ec;
  std::uintmax_t need = 1 << 20;
  for (const char* s : {"", "-wal"}) {
    const auto n = std::filesystem::file_size(db_path + s, ec);
    if (!ec) need += n + n / 10;
  }
  struct statvfs fs {};
  if (::statvfs(dir.c_str(), &fs) != 0) return;  // unknown: the writer reports a full disk itself
  const std::uintmax_t avail = static_cast<std::uintmax_t>(fs.f_bavail) * fs.f_frsize;
  if (avail < need)
    throw std::runtime_error("the re-execution needs about " + std::to_string(need >> 20) + " MB in " + dir.string() +
                             " (the log's size), but only " + std::to_string(avail >> 20) +
                             " MB are free; set TMPDIR to a directory with room");
}

// A log of a run that did not finish is verified as a prefix: re-executed only to two
// cycles past its last record, so that every logged row has its counterpart (nothing
// before a cycle's start depends on the cycles after it).
void shorten_to_prefix(Database& logged, RunConfig& rc) {
  const std::int64_t last = last_time_ns(logged);
  const std::int64_t dt = std::max<std::int64_t>(rc.timing.dt.ns(), 1);
  const std::int64_t cycles = last < 0 ? 1 : last / dt + 2;
  rc.timing.cycles = static_cast<int>(std::min<std::int64_t>(rc.timing.cycles, cycles));
}

// Re-executes rc into a fresh log at `path`; false if stopped first. `result`: the run.
bool re_execute(const RunConfig& rc, const std::string& path, const std::function<bool()>& stopped, unsigned threads,
                RunResult& result) {
  eventlog::EventLogWriter w(path, run_info(rc));
  RunOptions opt;
  opt.extra_sink = &w;
  opt.should_stop = stopped;
  opt.threads = threads;
  opt.keep_states = false;  // the log has them
  const RunResult r = run_scenario(rc, opt);
  if (stopped()) return false;  // the writer and then the temporary file are removed
  w.finish("finished", "", r.fingerprint, r.events);
  result = r;
  return true;
}

// "dmpcsim VERSION (git REVISION)" of the log's writer.
std::string written_by(Database& db) {
  Statement q(db, "SELECT coalesce(dmpcsim_version, '?') AS version, coalesce(git_revision, '?') AS revision FROM run WHERE id = 1");
  return q.step() ? "dmpcsim " + q.get_text("version") + " (git " + q.get_text("revision") + ")" : "an unknown dmpcsim";
}

// A finished log's run row against the re-execution: its fingerprint, event count and
// summary (without the measured wall-clock fields) are the re-execution's, or an edit or
// another run's row is named on `out`. `has_summary`: the log holds one.

bool same_run_row(Database& logged, Database& fresh, const RunResult& r, std::ostream& out, bool& has_summary) {
  // Another version may hash or summarise differently (docs/DETERMINISM.md): said with a mismatch.
  const std::string by = written_by(logged), self = written_by(fresh);
  const std::string versions =
      by == self ? "" : "  (the log was written by " + by + ", this is " + self +
                            ": fingerprints and summary definitions may differ between versions, docs/DETERMINISM.md; "
                            "run the scenario again with this one to compare)\n";
  const auto mismatch = [&](const std::string& what) {
    out << what << versions;
    return false;
  };
  Statement q(logged, "SELECT fingerprint, events, summary_json FROM run WHERE id = 1");
  if (!q.step()) return false;
  const std::string fp = q.is_null("fingerprint") ? "NULL" : q.get_text("fingerprint");
  if (fp != r.fingerprint)
    return mismatch("the run's fingerprint differs: logged " + fp + ", re-executed " + r.fingerprint +
                    " (the rows are identical: the run row was edited, or is another run's)\n");
  const std::string events = q.is_null("events") ? "NULL" : std::to_string(q.get_int("events"));
  if (events != std::to_string(r.events))
    return mismatch("the run's event count differs: logged " + events + ", re-executed " + std::to_string(r.events) + "\n");
  has_summary = !q.is_null("summary_json");
  if (!has_summary) return true;  // a log written without one (by the library, not dmpcsim run): nothing shown to compare
  summary::Summary stored;
  try {
    stored = parse_summary_json(q.get_text("summary_json"), "run.summary_json");
  } catch (const std::exception& e) {
    out << "the run's summary does not parse: " << e.what() << "\n";
    return false;
  }
  const std::string diff = reproducible_differences(stored, parse_summary_json(summary_json(r), "the re-execution's summary"));
  if (!diff.empty())
    return mismatch("the run's summary differs from the re-execution's (wall-clock fields excepted; \"deleted\": in the log only, "
                    "\"added\": in the re-execution only, \"modified\": logged -> re-executed; a proto3 zero is absent):\n" + diff);
  return true;
}

enum class Compared { same, diverged, stopped };

// Compares `cols` of `table` row by row in sequence order, naming the first divergence on
// `out`; `rows` counts the rows found identical. With `prefix`, the log may end first.
Compared compare_table(Database& logged, Database& fresh, const std::string& table, const std::string& cols, bool prefix,
                       const std::function<bool()>& stopped, std::ostream& out, std::uint64_t& rows) {
  const std::string order = table == "events" ? " ORDER BY seq" : table == "robots" ? " ORDER BY robot" : " ORDER BY event_seq";
  Statement a(logged, LogFile::sql("SELECT " + cols + " FROM " + table + order));  // the log: through our own views
  Statement b(fresh, "SELECT " + cols + " FROM " + table + order);
  const auto diverged = [&](std::uint64_t row, const std::string& what) {
    out << "first divergence in " << table << " at row " << row << what;
    return Compared::diverged;
  };
  for (std::uint64_t row = 0;; ++row) {
    if ((row & 0xffff) == 0xffff && stopped()) return Compared::stopped;
    const bool ha = a.step();
    const bool hb = ha || !prefix ? b.step() : false;
    if (!ha && !hb) return Compared::same;
    if (!ha) {
      if (prefix) return Compared::same;  // an interrupted run's log is a prefix of the re-execution
      return diverged(row, ": the log ends here, the re-execution goes on:\n  re-executed: " + row_text(b) + "\n");
    }
    if (!hb) return diverged(row, ": the re-execution ends here, the log goes on:\n  logged:      " + row_text(a) + "\n");
    for (int i = 0; i < a.columns(); ++i)
      if (!a.same_column(i, b, i))
        return diverged(row, ", column " + a.column_name(i) + ":\n  logged:      " + row_text(a) + "\n  re-executed: " +
                                 row_text(b) + "\n");
    ++rows;
  }
}

}  // namespace

int verify_log(const std::string& db_path, std::ostream& out, const std::function<bool()>& should_stop, unsigned threads,
               const LoadOptions& options) {
  const auto log = open_log(db_path, options);
  RunConfig rc = log->config();
  log->require_reproducible("replay --verify", rc);  // before the level: no re-run at level full would do
  log->require_full("replay --verify");              // it compares every record
  Database& logged = log->db;
  const bool prefix = !log->finished();
  if (prefix) shorten_to_prefix(logged, rc);
  const bool stop_given = static_cast<bool>(should_stop);
  const std::function<bool()> stopped = [&] { return stop_given && should_stop(); };

  std::error_code tmp_ec;
  const std::filesystem::path tmp_dir = std::filesystem::temp_directory_path(tmp_ec);
  if (tmp_ec) {  // named, not "filesystem error: temp_directory_path"
    const char* env = std::getenv("TMPDIR");
    throw std::invalid_argument(std::string("TMPDIR=") + (env ? env : "") + ": " + tmp_ec.message() +
                                "; the re-execution's temporary log goes there: set TMPDIR to a writable directory with room");
  }
  check_free_space(db_path, tmp_dir);
  const std::string tmp = (tmp_dir / ("dmpcsim-verify-" + std::to_string(::getpid()) + ".sqlite")).string();
  struct Cleanup {
    std::string p;
    ~Cleanup() {
      std::error_code ec;
      for (const char* s : {"", "-wal", "-shm", "-journal", ".replaced"}) std::filesystem::remove(p + s, ec);
    }
  } cleanup{tmp};
  RunResult re;
  if (!re_execute(rc, tmp, stopped, threads, re)) return 130;
  Database fresh(tmp, Database::Mode::read_only);
  std::uint64_t compared = 0;
  for (const auto& [table, cols] : kCompared)
    switch (compare_table(logged, fresh, table, cols, prefix && table != "robots", stopped, out, compared)) {
      case Compared::same: break;
      case Compared::diverged: return 1;
      case Compared::stopped: return 130;
    }
  bool has_summary = false;
  if (!prefix && !same_run_row(logged, fresh, re, out, has_summary)) return 1;
  out << "verified: " << compared << " rows of events, messages, states, admm and robots"
      << (prefix        ? " are identical to a re-execution (the log is of a run that did not finish: compared as a prefix, re-executed to t = "
          : has_summary ? ", and the run's fingerprint, event count and summary, are identical to a re-execution"
                        : ", and the run's fingerprint and event count, are identical to a re-execution (the log holds no summary)");
  if (prefix) out << seconds_text(re.sim_time_s) << " s; its fingerprint is of the prefix, not compared)";
  out << "\n";
  return 0;
}

}  // namespace dmpc::study
