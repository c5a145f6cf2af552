// A log's views and tables as CSV files (dmpcsim export).
#include <charconv>
#include <filesystem>
#include <ostream>

#include "dmpc/app/csv.hpp"
#include "dmpc/app/replay.hpp"
#include "log_file.hpp"

namespace dmpc::app {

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

void export_csv(const std::string& db_path, const std::string& dir, std::ostream& out, bool kept_only) {
  const auto log = open_log(db_path);
  eventlog::Database& db = log->db;
  const std::vector<const char*> tables = exported(*log, kept_only);
  create_output_dir(dir, "--csv");
  for (const char* what : tables) {
    const std::string w = what;
    // message_counts is a view (of edge_counts): ordered by its key as the table of schema
    // 4 was (a broadcast, fate NULL, after the decisions of its kind), then its counts (rows
    // equal in every column cannot be told apart).
    const std::string order = w == "events"           ? " ORDER BY seq"
                              : w == "topology"       ? " ORDER BY rowid"
                              : w == "message_counts" ? " ORDER BY cycle, src, dst, kind, fate IS NULL, fate, messages, bytes"
                                                      : "";
    Statement q(db, "SELECT * FROM " + w + order);
    std::vector<std::string> header;
    for (int i = 0; i < q.columns(); ++i) header.push_back(q.column_name(i));
    CsvWriter csv(header);
    while (q.step()) {
      std::vector<std::string> fields;
      for (int i = 0; i < q.columns(); ++i) fields.push_back(csv_cell(q, i));
      csv.row(fields);
    }
    const std::string path = (std::filesystem::path(dir) / (w + ".csv")).string();
    write_file_atomic(path, csv.text());
    out << path << ": " << csv.rows() << " rows\n";
  }
}

}  // namespace dmpc::app
