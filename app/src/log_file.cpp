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
}

RunConfig LogFile::config(const std::vector<Override>& overrides, const LoadOptions& options) const {
  return load_scenario_text(scenario_text, db.path() + " (stored scenario)", overrides, &seed, options);
}

std::unique_ptr<LogFile> open_log(const std::string& path) { return std::make_unique<LogFile>(path); }

RunConfig stored_scenario(const std::string& db_path, const std::vector<Override>& overrides, const LoadOptions& options) {
  return open_log(db_path)->config(overrides, options);
}

}  // namespace dmpc::app
