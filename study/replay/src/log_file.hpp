#pragma once
// A run's event log opened for reading, its schema version checked: the one way replay,
// verification and export open a log.
#include <cstdint>
#include <memory>
#include <string>

#include "dmpc/scenario/scenario.hpp"
#include "dmpc/eventlog/sqlite.hpp"

namespace dmpc::study {

struct LogFile {
  explicit LogFile(const std::string& path);
  eventlog::Database db;      // read-only
  std::string scenario_text;  // the run's effective scenario
  std::string status;         // finished, interrupted, failed, running
  std::uint64_t seed = 0;
  std::string level = "full";  // run.db_level: full, states or summary (docs/EVENTLOG.md, "Log levels")
  std::string origin = "run";  // run.origin: run, network-from-log or live (a log without the column: run)

  // Throws std::invalid_argument (exit status 2) unless the log is of level full: `what`
  // (e.g. "replay --verify") needs every message record, which the lower levels do not keep.
  // `hint` is appended to the advice.
  void require_full(const std::string& what, const std::string& hint = "") const;
  // Throws std::invalid_argument (exit status 2) unless a re-execution of the stored
  // scenario alone can give this log's events: not a replay --network-from-log's log (its
  // network came from another log), not a live run's, and no measured compute time in
  // `rc` (the stored scenario). `what` names the command. `network` false: the command
  // takes the network's decisions from this log (replay --robot), so that one written by
  // replay --network-from-log will do.
  void require_reproducible(const std::string& what, const RunConfig& rc, bool network = true) const;

  // The stored scenario with `overrides` applied. The stored scenario itself already ran,
  // so the reproductions (verify, re-drive, the recorded network) load it with the size
  // limits lifted; a changed replay passes the user's options.
  RunConfig config(const std::vector<Override>& overrides = {}, const LoadOptions& options = {true}) const;

 private:
  void read_run();  // the run row's fields
};

// Opens the log at `path`; throws std::invalid_argument if it does not exist, and
// eventlog::SqliteError naming the file if it is not a dmpcsim event log or has another
// schema version than this dmpcsim's.
std::unique_ptr<LogFile> open_log(const std::string& path);

}  // namespace dmpc::study
