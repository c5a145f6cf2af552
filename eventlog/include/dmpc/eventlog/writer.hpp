#pragma once
// EventLogWriter: a TraceSink that writes every trace record of a run to a SQLite file
// (schema: eventlog/schema.sql, documented in docs/EVENTLOG.md).
//
// Rows go through reused prepared statements in batched transactions (BEGIN IMMEDIATE ...
// COMMIT every `batch_rows` rows and at flush()). The file is in WAL mode, so after a
// crash or kill -9 it still opens and every committed batch is intact; the run row says
// 'running' until finish() records 'finished', 'interrupted' or 'failed'. Indexes are
// built by finish(). Errors (disk full, read-only, locked) throw SqliteError naming the
// file; after an error the writer refuses further rows.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dmpc/core/trace.hpp"
#include "dmpc/eventlog/sqlite.hpp"

namespace dmpc::eventlog {

inline constexpr int kSchemaVersion = 1;

// The schema's SQL: tables and views, and the indexes built after the run.
std::string_view schema_tables();
std::string_view schema_indexes();

struct RunInfo {
  std::string scenario_name;
  std::string scenario_text;
  std::uint64_t seed = 0;
  std::vector<std::pair<double, double>> robots;        // start positions
  std::vector<std::pair<int, std::string>> message_kinds;  // kind code -> name
};

class EventLogWriter final : public TraceSink {
 public:
  EventLogWriter(const std::string& path, const RunInfo& info, std::size_t batch_rows = 50000);
  ~EventLogWriter() override;

  // Commits what is pending.
  void flush();
  // Commits, records the status (and error text, fingerprint and event count), builds the
  // indexes. Safe to call once; the destructor calls finish("failed") if it was not.
  void finish(const std::string& status, const std::string& error = {}, const std::string& fingerprint = {},
              std::uint64_t events = 0);
  std::uint64_t rows() const { return rows_; }
  const std::string& path() const { return db_.path(); }

 private:
  void do_record(const TraceRecord& r) override;
  void begin_batch();

  Database db_;
  std::unique_ptr<Statement> ins_event_, ins_msg_, ins_state_, ins_admm_, ins_topo_;
  std::unique_ptr<Transaction> tx_;
  std::size_t batch_rows_, pending_ = 0;
  std::uint64_t seq_ = 0, rows_ = 0;
  bool finished_ = false, broken_ = false;
};

}  // namespace dmpc::eventlog
