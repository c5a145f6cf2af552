#pragma once
// EventLogWriter: a TraceSink that writes every trace record of a run to a SQLite file
// (schema: eventlog/schema.sql, documented in docs/EVENTLOG.md).
//
// record() only copies the record into a chunk; a writer thread (Mode::background, the
// default) or record() itself (Mode::inline) turns the chunks into rows, through reused
// prepared statements in batched transactions (COMMIT every `batch_rows` rows and at each
// flush()). The record stream is written in order, so the log is the same either way.
// The file is in WAL mode, so after a crash or kill -9 it still opens and every committed
// batch is intact; the run row says 'running' until finish() records 'finished',
// 'interrupted' or 'failed'. Indexes are built by finish(). Errors (disk full, read-only,
// locked) throw SqliteError naming the file: from the constructor, or from the first
// record(), flush() or finish() after the writer thread met them; after an error the
// writer refuses further rows.
#include <condition_variable>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "dmpc/core/trace.hpp"
#include "dmpc/eventlog/sqlite.hpp"

namespace dmpc::eventlog {

inline constexpr int kSchemaVersion = 2;

// The schema's SQL: tables and views, and the indexes built after the run.
std::string_view schema_tables();
std::string_view schema_indexes();

struct RunInfo {
  std::string scenario_name;
  std::string scenario_text;
  std::uint64_t seed = 0;
  std::vector<std::pair<double, double>> robots;        // start positions
  double robot_radius = 0;
  std::vector<std::pair<int, std::string>> message_kinds;  // kind code -> name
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
  const std::string& path() const { return db_.path(); }

 private:
  // Records as recorded, with their message bytes copied into `bytes`.
  struct Chunk {
    std::vector<TraceRecord> records;
    std::vector<std::pair<std::uint32_t, std::uint32_t>> blobs;  // (offset, size) in bytes, per record
    std::string bytes;
    bool commit = false;  // commit after this chunk
  };
  static constexpr std::size_t kChunkRecords = 4096, kMaxQueuedChunks = 64;

  void do_record(const TraceRecord& r) override;
  void submit(bool commit);
  void rethrow_if_failed();
  void writer_loop();
  void write_chunk(const Chunk& c);
  void write_row(const TraceRecord& r, std::string_view blob);
  void commit_batch();
  struct MessageRow {  // points into the chunk being written (rows are written before it is released)
    const TraceRecord* r;
    std::int64_t seq;
    std::string_view blob;
  };
  static constexpr std::size_t kMessageRowsPerInsert = 32;
  static void bind_message(Statement& s, int offset, const MessageRow& row);
  void write_messages();

  Database db_;
  std::unique_ptr<Statement> ins_event_, ins_msg_, ins_msgs_, ins_state_, ins_admm_, ins_topo_;
  std::vector<MessageRow> msg_rows_;  // writer side: message rows not yet inserted
  std::unique_ptr<Transaction> tx_;
  std::size_t batch_rows_, pending_ = 0;  // writer side
  std::uint64_t seq_ = 0;                 // writer side
  Mode mode_;
  Chunk current_;                         // recording side
  bool finished_ = false;

  // Between the two sides.
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Chunk> queue_;
  std::vector<Chunk> spare_;  // written chunks, cleared, for reuse
  bool busy_ = false, stop_ = false;
  std::exception_ptr error_;
  std::thread thread_;
};

}  // namespace dmpc::eventlog
