#include "log_file.hpp"

#include <filesystem>
#include <stdexcept>

#include "dmpc/app/replay.hpp"
#include "dmpc/eventlog/writer.hpp"

namespace dmpc::app {

namespace {
std::string existing(const std::string& path) {
  // A missing log is bad input (exit status 2); an unreadable one is an SqliteError (1).
  if (!std::filesystem::exists(path)) throw std::invalid_argument(path + ": no such file");
  return path;
}
}  // namespace

LogFile::LogFile(const std::string& path) : db(existing(path), eventlog::Database::Mode::read_only) {
  {
    eventlog::Statement v(db, "SELECT schema_version FROM run WHERE id = 1");
    if (v.step() && v.get_int(0) != eventlog::kSchemaVersion)
      throw eventlog::SqliteError(db.path() + ": event-log schema version " + std::to_string(v.get_int(0)) +
                                  ", this dmpcsim reads version " + std::to_string(eventlog::kSchemaVersion));
  }
  eventlog::Statement q(db, "SELECT scenario_text, seed, status FROM run WHERE id = 1");
  if (!q.step()) throw eventlog::SqliteError(db.path() + ": no run row (not a dmpcsim event log?)");
  scenario_text = q.get_text(0);
  seed = static_cast<std::uint64_t>(q.get_int(1));
  status = q.get_text(2);
  // A log written before levels existed has no db_level column: it is a full log.
  eventlog::Statement cols(db, "SELECT 1 FROM pragma_table_info('run') WHERE name = 'db_level'");
  if (cols.step()) {
    eventlog::Statement l(db, "SELECT db_level FROM run WHERE id = 1");
    if (l.step()) level = l.get_text(0);
  }
}

void LogFile::require_full(const std::string& what, const std::string& hint) const {
  if (level == "full") return;
  throw std::invalid_argument(db.path() + ": " + what + " needs a log of level 'full' (every message record), but this log is of "
                              "level '" + level + "'; log the run again with --db-level full, the default" + hint +
                              " (docs/EVENTLOG.md, \"Log levels\")");
}

RunConfig LogFile::config(const std::vector<Override>& overrides, const LoadOptions& options) const {
  return load_scenario_text(scenario_text, db.path() + " (stored scenario)", overrides, &seed, options);
}

std::unique_ptr<LogFile> open_log(const std::string& path) { return std::make_unique<LogFile>(path); }

RunConfig stored_scenario(const std::string& db_path, const std::vector<Override>& overrides, const LoadOptions& options) {
  return open_log(db_path)->config(overrides, options);
}

}  // namespace dmpc::app
