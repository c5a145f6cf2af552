#pragma once
// EventLogWriter: a TraceSink that writes every trace record of a run to a SQLite file
// (schema: eventlog/schema.sql, documented in docs/EVENTLOG.md).
//
// record() only appends the record, compactly encoded, to a chunk; a writer thread
// (Mode::background, the default) or record() itself (Mode::inline_) turns the chunks into
// rows of the table of each record's kind (core/trace_kinds.hpp), in batched transactions
// (COMMIT every `batch_rows` rows, and at a flush() if the last commit is 100 ms of wall
// time old or more). The record stream is written in order, so the log is the same either
// way. In background mode the writer thread also creates the tables, while the run starts.
// The file is in WAL mode, so after a crash or kill -9 it still opens and every committed
// batch is intact; the run row says 'running' until finish() records 'finished',
// 'interrupted' or 'failed'. finish() builds the index. Errors (disk full, read-only,
// locked) throw SqliteError naming the file: from the constructor (a missing directory, a
// log locked by another connection), or from the next flush() or finish() after the writer
// met them (record() then drops records instead of throwing inside the simulation).
//
// The machinery lives in eventlog/src/: the record codec (codec.*), the hand-off to the
// writer thread (pipe.*), the routing to tables (router.*, row_buffers.*) and the run
// metadata (run_metadata.*).
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "dmpc/core/trace.hpp"
#include "dmpc/eventlog/sqlite.hpp"  // SqliteError

namespace dmpc::eventlog {

inline constexpr int kSchemaVersion = 5;
// PRAGMA application_id of every log (the bytes "DMPC"): what marks a file as a dmpcsim log.
inline constexpr std::uint32_t kApplicationId = 0x444D5043;

// A path that --db must not replace: exit status 2 (an std::invalid_argument).
class NotReplaceable : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// Throws NotReplaceable unless a log may be written at `path`: nothing is there, or a
// dmpcsim log (SQLite header, and application_id kApplicationId or a run table with a
// schema_version), or with `force` any regular file. A directory, a symbolic link, a
// device, FIFO or socket is refused even with `force`. Call it before anything is written;
// it only reads.
void check_replaceable(const std::string& path, bool force);

// The schema's SQL: tables and views, and the indexes built after the run.
std::string_view schema_tables();
std::string_view schema_indexes();

// How much of a run a log keeps (docs/EVENTLOG.md, "Log levels"), recorded in run.db_level.
//  full:    every trace record (the default).
//  states:  every record but the message records (msg.tx, msg.rx), which are counted per
//           MPC cycle, sender, receiver and fate, for each kind, instead (the table
//           edge_counts; the view message_counts, a row per kind).
//  summary: no trace record: the run row (scenario, summary), robots, kinds and fates.
enum class Level { full, states, summary };
std::string_view level_name(Level level);
// The level called `name` (full, states, summary), or std::nullopt.
std::optional<Level> level_from_name(std::string_view name);

struct RunInfo {
  std::string scenario_name;
  std::string scenario_text;
  std::uint64_t seed = 0;
  std::vector<std::pair<double, double>> robots;        // start positions
  double robot_radius = 0;
  std::vector<std::pair<int, std::string>> message_kinds;  // kind code -> name
  // The receiver decisions that msg.rx records carry as their cause, by code; code 0 is
  // 'delivered' (the only decision with a delay). A msg.rx record with another cause is
  // kept in the records table.
  std::vector<std::string> fates;
  Level level = Level::full;
  // What writes the log (run.origin): "run" (a run of the scenario alone, which replay
  // --verify can re-execute), "network-from-log" (replay --network-from-log: the network
  // of another log imposed) or "live" (real sockets and clocks).
  std::string origin = "run";
};

class EventLogWriter final : public TraceSink {
 public:
  enum class Mode { background, inline_ };
  EventLogWriter(const std::string& path, const RunInfo& info, std::size_t batch_rows = 50000,
                 Mode mode = Mode::background);
  ~EventLogWriter() override;
  EventLogWriter(const EventLogWriter&) = delete;
  EventLogWriter& operator=(const EventLogWriter&) = delete;

  // Asks for a commit of everything recorded so far. In background mode it returns at once
  // and the commit follows; wait_idle() waits for it.
  void flush();
  // Waits until every record so far is committed; rethrows a writer error.
  void wait_idle();
  // phi sampled on a regular grid (values[iy * nx + ix] at (x0 + ix dx, y0 + iy dy)), for
  // the field_grid table. Call after the run, before finish().
  struct FieldGrid {
    int nx = 0, ny = 0;
    double x0 = 0, y0 = 0, dx = 0, dy = 0;
    std::vector<double> values;
  };
  void write_field(const FieldGrid& g);
  // Commits, records the status (and error text, fingerprint and event count), builds the
  // indexes. Safe to call once; the destructor calls finish("failed") if it was not.
  void finish(const std::string& status, const std::string& error = {}, const std::string& fingerprint = {},
              std::uint64_t events = 0, const std::string& summary_json = {});
  const std::string& path() const;
  // The run's start (run.started_at, written by finish()) when it is not the log's
  // creation: a live run's wall-clock time of virtual time 0 (docs/LIVE.md).
  void set_started_at(std::chrono::system_clock::time_point t);

 private:
  void do_record(const TraceRecord& r) override;
  class Impl;
  std::unique_ptr<Impl> impl_;
};

// Calls body() and returns what it returns. If it throws, finishes `log` (unless null) as
// 'failed' with the exception's message and rethrows: the log of a run that failed says so.
// An error of that finish is dropped; the run's own error is the one to report.
template <class Body>
auto finish_failed_if_throws(EventLogWriter* log, Body&& body) -> decltype(body()) {
  try {
    return body();
  } catch (const std::exception& e) {
    if (log) {
      try {
        log->finish("failed", e.what());
      } catch (...) {  // NOTE: the run's own error is the one to report
      }
    }
    throw;
  }
}

}  // namespace dmpc::eventlog
