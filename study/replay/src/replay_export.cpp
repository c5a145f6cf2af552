// A log's views and tables as CSV files (dmpcsim export).
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <ostream>

#include "dmpc/run/csv.hpp"
#include "dmpc/replay/replay.hpp"
#include "log_file.hpp"

namespace dmpc::study {

using eventlog::Statement;

namespace {

// Column i of the row as CSV text: NULL empty, text as is, an integer in full and a real
// in the CSV writer's number format (shortest round trip). Statement::describe() prints
// a real with %.17g, which reads back exactly, so it is re-formatted from its value.
std::string csv_cell(const Statement& s, int i) {
  if (s.is_null(i)) return "";
  const std::string v = s.describe(i);
  if (v.size() >= 2 && v.front() == '\'' && v.back() == '\'') return s.get_text(i);
  if (v.find_first_not_of("-0123456789") == std::string::npos) return v;  // an integer
  double x = 0;
  const auto r = std::from_chars(v.data(), v.data() + v.size(), x);
  return r.ec == std::errc() && r.ptr == v.data() + v.size() ? csv_number(x) : v;
}

// What export writes of a log of each level (docs/EVENTLOG.md, "Log levels"): of a lower
// level, with kept_only, the tables it keeps.
std::vector<const char*> exported(const LogFile& log, bool kept_only) {
  if (log.level == "full") return {"trajectories", "message_fates", "residuals", "run", "robots", "topology", "events"};
  if (!kept_only) log.require_full("export (message_fates.csv, events.csv)", ", or give --kept-only to write the tables this log keeps");
  if (log.level == "states") return {"trajectories", "residuals", "run", "robots", "topology", "message_counts"};
  return {"run", "robots"};
}

}  // namespace

bool export_csv(const std::string& db_path, const std::string& dir, std::ostream& out, bool kept_only,
                const std::function<bool()>& should_stop) {
  const auto log = open_log(db_path);
  eventlog::Database& db = log->db;
  const std::vector<const char*> tables = exported(*log, kept_only);
  std::error_code ec;
  const bool existed = std::filesystem::exists(dir, ec);
  create_output_dir(dir, "--csv");
  // (final path, staged path, rows): renamed into place once every table is written.
  struct Staged {
    std::string path, staged;
    std::size_t rows;
  };
  struct Cleanup {
    std::vector<Staged> files;
    std::string created;  // the directory, if this export made it and did not finish
    ~Cleanup() {
      for (const auto& f : files) std::remove(f.staged.c_str());
      std::error_code e;
      if (!created.empty()) std::filesystem::remove(created, e);  // only if empty
    }
  } staged;
  if (!existed) staged.created = dir;
  const auto stop = [&] { return should_stop && should_stop(); };
  for (const char* what : tables) {
    const std::string w = what;
    // message_counts is a view (of edge_counts): ordered by its key as the table of schema
    // 4 was (a broadcast, fate NULL, after the decisions of its kind), then its counts (rows
    // equal in every column cannot be told apart).
    const std::string order = w == "events"           ? " ORDER BY seq"
                              : w == "topology"       ? " ORDER BY rowid"
                              : w == "message_counts" ? " ORDER BY cycle, src, dst, kind, fate IS NULL, fate, messages, bytes"
                                                      : "";
    Statement q(db, LogFile::sql("SELECT * FROM " + w + order));
    std::vector<std::string> header;
    for (int i = 0; i < q.columns(); ++i) header.push_back(q.column_name(i));
    CsvWriter csv(header);
    for (std::size_t n = 0; q.step(); ++n) {
      if (n % 4096 == 0 && stop()) return false;
      std::vector<std::string> fields;
      for (int i = 0; i < q.columns(); ++i) fields.push_back(csv_cell(q, i));
      csv.row(fields);
    }
    const std::string path = (std::filesystem::path(dir) / (w + ".csv")).string();
    staged.files.push_back({path, path + ".export-" + std::to_string(::getpid()), csv.rows()});
    write_file_atomic(staged.files.back().staged, csv.text());
    if (stop()) return false;
  }
  for (auto& f : staged.files) {
    if (std::rename(f.staged.c_str(), f.path.c_str()) != 0)
      throw std::runtime_error(f.path + ": cannot replace (" + std::string(std::strerror(errno)) + ")");
    f.staged.clear();  // nothing to remove
    out << f.path << ": " << f.rows << " rows\n";
  }
  staged.created.clear();
  return true;
}

}  // namespace dmpc::study
