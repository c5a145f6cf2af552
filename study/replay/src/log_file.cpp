#include "log_file.hpp"

#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "dmpc/replay/replay.hpp"
#include "dmpc/eventlog/writer.hpp"

namespace dmpc::study {

namespace {
std::string existing(const std::string& path) {
  // A missing log, a directory, or a file that is not an SQLite database of dmpcsim's (by
  // its header and application_id) is bad input (exit status 2); an unreadable or corrupt
  // log is an SqliteError (1), unless its damage shows already in the run row (LogFile).
  if (!std::filesystem::exists(path)) throw std::invalid_argument(path + ": no such file");
  if (std::filesystem::is_directory(path)) throw std::invalid_argument(path + ": is a directory, not an event log");
  unsigned char h[72] = {};
  std::ifstream in(path, std::ios::binary);
  in.read(reinterpret_cast<char*>(h), sizeof h);
  if (in.gcount() == 0) throw std::invalid_argument(path + ": is empty, not an event log");
  {
    if (in.gcount() < static_cast<std::streamsize>(sizeof h) || std::memcmp(h, "SQLite format 3", 16) != 0)
      throw std::invalid_argument(path + ": is not a dmpcsim event log (not an SQLite database)");
    const std::uint32_t app = std::uint32_t{h[68]} << 24 | std::uint32_t{h[69]} << 16 | std::uint32_t{h[70]} << 8 | h[71];
    if (app != 0 && app != eventlog::kApplicationId)
      throw std::invalid_argument(path + ": is an SQLite database of another application (application_id " +
                                  std::to_string(app) + "), not a dmpcsim event log");
  }
  return path;
}
}  // namespace

LogFile::LogFile(const std::string& path) : db(existing(path), eventlog::Database::Mode::read_only) {
  try {
    read_run();
  } catch (const eventlog::SqliteError& e) {  // the file is damaged where every log has its run row: bad input
    const std::string why = e.what();  // "...: cannot prepare '...': <SQLite's reason>"
    const auto at = why.rfind(": ");
    throw std::invalid_argument(db.path() + ": is not a readable dmpcsim event log (truncated or corrupt?): " +
                                (at == std::string::npos ? why : why.substr(at + 2)));
  }
}

void LogFile::read_run() {
  {
    eventlog::Statement t(db, "SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = 'run'");
    if (!t.step()) throw std::invalid_argument(db.path() + ": is an SQLite database without a run table, not a dmpcsim event log");
  }
  {
    eventlog::Statement v(db, "SELECT schema_version FROM run WHERE id = 1");
    if (v.step() && v.get_int(0) != eventlog::kSchemaVersion)
      throw std::invalid_argument(db.path() + ": event-log schema version " + std::to_string(v.get_int(0)) +
                                  ", this dmpcsim reads version " + std::to_string(eventlog::kSchemaVersion));
  }
  eventlog::Statement q(db, "SELECT scenario_text, seed, status FROM run WHERE id = 1");
  if (!q.step()) throw std::invalid_argument(db.path() + ": has no run row, not a dmpcsim event log");
  scenario_text = q.get_text(0);
  seed = static_cast<std::uint64_t>(q.get_int(1));
  status = q.get_text(2);
  // Every log of this schema version has db_level (older versions are refused above);
  // without the column (a hand-made file), it is read as a full log.
  eventlog::Statement cols(db, "SELECT 1 FROM pragma_table_info('run') WHERE name = 'db_level'");
  if (cols.step()) {
    eventlog::Statement l(db, "SELECT db_level FROM run WHERE id = 1");
    if (l.step()) level = l.get_text(0);
  }
  eventlog::Statement ocol(db, "SELECT 1 FROM pragma_table_info('run') WHERE name = 'origin'");
  if (ocol.step()) {
    eventlog::Statement o(db, "SELECT origin FROM run WHERE id = 1");
    if (o.step()) origin = o.get_text(0);
  }
}

void LogFile::require_reproducible(const std::string& what, const RunConfig& rc, bool network) const {
  if (network && origin == "network-from-log")
    throw std::invalid_argument(db.path() + ": " + what + " re-executes the stored scenario, but this log was written by replay "
                                "--network-from-log: its network's decisions were imposed from another log, which the "
                                "re-execution does not have (run.origin 'network-from-log'); verify the log it replayed "
                                "instead (docs/REPLAY.md)");
  if (origin == "live")
    throw std::invalid_argument(db.path() + ": " + what + " re-executes the stored scenario in virtual time, but this log is of "
                                "a live run (run.origin 'live'): its messages crossed real sockets and its solve times are "
                                "wall-clock ones, which no re-execution reproduces (docs/LIVE.md)");
  if (rc.timing.compute == agents::ComputeTime::measured)
    throw std::invalid_argument(db.path() + ": " + what + " needs a reproducible run, but the stored scenario has "
                                "timing.compute_time \"measured\": its events depend on the solves' wall-clock time "
                                "(docs/DETERMINISM.md)");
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

}  // namespace dmpc::study
