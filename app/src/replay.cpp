#include "dmpc/app/replay.hpp"

#include <filesystem>
#include <ostream>
#include <sstream>
#include <unistd.h>

#include "wire.pb.h"

namespace dmpc::app {

using eventlog::Database;
using eventlog::Statement;

eventlog::RunInfo run_info(const RunConfig& rc) {
  eventlog::RunInfo info;
  info.scenario_name = rc.name;
  info.scenario_text = rc.scenario_text;
  info.seed = rc.seed;
  for (const auto& p : rc.start) info.robots.emplace_back(p.x(), p.y());
  const auto* d = wire::Envelope::Kind_descriptor();
  for (int i = 0; i < d->value_count(); ++i) {
    std::string n = d->value(i)->name();
    for (auto& ch : n) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    info.message_kinds.emplace_back(d->value(i)->number(), n);
  }
  return info;
}

namespace {

struct Stored {
  std::string text, status;
  std::uint64_t seed = 0;
};
Stored read_run(Database& db) {
  Statement q(db, "SELECT scenario_text, seed, status FROM run WHERE id = 1");
  if (!q.step()) throw eventlog::SqliteError(db.path() + ": no run row (not a dmpcsim event log?)");
  return {q.get_text(0), q.get_text(2), static_cast<std::uint64_t>(q.get_int(1))};
}

// Columns compared per table (measured wall-clock columns are not reproducible).
const std::vector<std::pair<std::string, std::string>> kCompared{
    {"events", "seq, t_ns, kind, robot, peer, a, b, c, d, detail, v0, v1, v2, v3, v4, v5"},
    {"messages", "id, kind, src, dst, cycle, iteration, t_sent_ns, t_recv_ns, size_bytes, fate, payload, event_seq"},
    {"states", "t_ns, robot, x_m, y_m, theta1, theta2, phi, event_seq"},
    {"admm", "cycle, iteration, robot, t_ns, primal_residual, dual_residual, cost, status, solver_iterations, event_seq"},
};

bool same_value(const Statement& a, const Statement& b, int i) {
  return a.describe(i) == b.describe(i);
}

std::string row_text(const Statement& s) {
  std::string o;
  for (int i = 0; i < s.columns(); ++i) o += (i ? ", " : "") + s.column_name(i) + "=" + s.describe(i);
  return o;
}

}  // namespace

RecordedNetwork::RecordedNetwork(const std::string& db_path) {
  if (!std::filesystem::exists(db_path)) throw eventlog::SqliteError(db_path + ": no such file");
  Database db(db_path, Database::Mode::read_only);
  (void)read_run(db);
  Statement q(db, "SELECT src, dst, kind, cycle, iteration, fate, t_sent_ns, t_recv_ns FROM messages WHERE dst IS NOT NULL");
  while (q.step()) {
    const std::string fate = q.get_text(5);
    netsim::Fate f = netsim::Fate::delivered;
    bool known = false;
    for (std::size_t i = 0; i < netsim::kFateCount; ++i)
      if (netsim::kFateNames[i] == fate) {
        f = static_cast<netsim::Fate>(i);
        known = true;
      }
    if (!known) throw eventlog::SqliteError(db_path + ": messages.fate '" + fate + "' is not a known fate");
    if (f == netsim::Fate::decode_error) continue;  // decided by the receiver; the 'delivered' row stands
    const Duration delay = q.is_null(7) ? Duration{} : Duration::nanoseconds(q.get_int(7) - q.get_int(6));
    fates_[{static_cast<int>(q.get_int(0)), static_cast<int>(q.get_int(1)), static_cast<std::uint32_t>(q.get_int(2)),
            static_cast<std::uint32_t>(q.get_int(3)), static_cast<std::uint32_t>(q.get_int(4))}] = {f, delay};
  }
}

std::optional<netsim::RecordedFate> RecordedNetwork::do_lookup(netsim::NodeId src, netsim::NodeId dst,
                                                               netsim::MessageMeta m) const {
  auto it = fates_.find({src, dst, m.kind, m.cycle, m.iteration});
  if (it == fates_.end()) return std::nullopt;
  return it->second;
}

RunConfig stored_scenario(const std::string& db_path, const std::vector<Override>& overrides) {
  if (!std::filesystem::exists(db_path)) throw eventlog::SqliteError(db_path + ": no such file");
  Database db(db_path, Database::Mode::read_only);
  const Stored st = read_run(db);
  return load_scenario_text(st.text, db_path + " (stored scenario)", overrides, &st.seed);
}

int verify_log(const std::string& db_path, std::ostream& out) {
  if (!std::filesystem::exists(db_path)) throw eventlog::SqliteError(db_path + ": no such file");
  Database logged(db_path, Database::Mode::read_only);
  const Stored st = read_run(logged);
  const RunConfig rc = load_scenario_text(st.text, db_path + " (stored scenario)", {}, &st.seed);
  const bool prefix = st.status != "finished";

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
    Statement a(logged, "SELECT " + cols + " FROM " + table + " ORDER BY rowid");
    Statement b(fresh, "SELECT " + cols + " FROM " + table + " ORDER BY rowid");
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
        if (!same_value(a, b, i)) {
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

namespace {
std::string csv_field(const Statement& s, int i) {
  if (s.is_null(i)) return "";
  std::string v = s.describe(i);
  if (v.size() >= 2 && v.front() == '\'' && v.back() == '\'') v = s.get_text(i);
  if (v.find_first_of(",\"\n") != std::string::npos) {
    std::string q = "\"";
    for (char c : v) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    return q + "\"";
  }
  return v;
}
}  // namespace

void export_csv(const std::string& db_path, const std::string& dir, std::ostream& out) {
  if (!std::filesystem::exists(db_path)) throw eventlog::SqliteError(db_path + ": no such file");
  Database db(db_path, Database::Mode::read_only);
  (void)read_run(db);
  std::filesystem::create_directories(dir);
  for (const char* what : {"trajectories", "message_fates", "residuals", "run", "robots", "topology", "events"}) {
    Statement q(db, std::string("SELECT * FROM ") + what + (std::string(what) == "run" ? "" : " ORDER BY rowid"));
    std::ostringstream csv;
    for (int i = 0; i < q.columns(); ++i) csv << (i ? "," : "") << q.column_name(i);
    csv << "\n";
    std::uint64_t n = 0;
    while (q.step()) {
      for (int i = 0; i < q.columns(); ++i) csv << (i ? "," : "") << csv_field(q, i);
      csv << "\n";
      ++n;
    }
    const std::string path = (std::filesystem::path(dir) / (std::string(what) + ".csv")).string();
    write_file_atomic(path, csv.str());
    out << path << ": " << n << " rows\n";
  }
}

}  // namespace dmpc::app
