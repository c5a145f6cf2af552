#pragma once
// The run's metadata in the log: the schema and the run row (with the build that wrote
// it), robots, message kinds and fates at the start; status, error, fingerprint, event
// count and summary at the end. Wall-clock times here are metadata only.
#include <chrono>
#include <cstdint>
#include <optional>
#include <string>

#include "dmpc/eventlog/sqlite.hpp"
#include "dmpc/eventlog/writer.hpp"

namespace dmpc::eventlog {

// Sets the connection's pragmas, creates the tables and writes the run row ('running')
// (with the log level) and the tables robots, message_kinds and fates, in one transaction.
void write_run_start(Database& db, const RunInfo& info);

struct RunEnd {
  std::string status, error, fingerprint;
  std::uint64_t events = 0;
  std::string summary_json;
  // When set, replaces run.started_at (a live run: the wall-clock time of virtual time 0).
  std::optional<std::chrono::system_clock::time_point> started_at;
};
// Records how the run ended (empty strings are stored as NULL), in one transaction.
void write_run_end(Database& db, const RunEnd& end);

}  // namespace dmpc::eventlog
