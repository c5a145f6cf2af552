#pragma once
// EventLogWriter: a TraceSink that writes every trace record of a run to a SQLite file
// (schema: eventlog/schema.sql, documented in docs/EVENTLOG.md).
//
// record() only appends the record, compactly encoded, to a chunk; a writer thread
// (Mode::background, the default) or record() itself (Mode::inline_) turns the chunks into
// rows of the table of each record's kind, through one reused INSERT ... SELECT per table
// and chunk, in batched transactions (COMMIT every `batch_rows` rows, and at a flush() if
// the last commit is 100 ms of wall time old or more).
// The record stream is written in order, so the log is the same either way. In background
// mode the writer thread also creates the tables, while the run starts. The file is in WAL
// mode, so after a crash or kill -9 it still opens and every committed batch is intact;
// the run row says 'running' until finish() records 'finished', 'interrupted' or
// 'failed'. finish() builds the index. Errors (disk full, read-only, locked) throw
// SqliteError naming the file: from the constructor (a missing directory, a log locked by
// another connection), or from the next flush() or finish() after the writer met them
// (record() then drops records instead of throwing inside the simulation).
#include <array>
#include <chrono>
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

inline constexpr int kSchemaVersion = 3;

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
  // The receiver decisions that msg.rx records carry as their cause, by code; code 0 is
  // 'delivered' (the only decision with a delay). A msg.rx record with another cause is
  // kept in the records table.
  std::vector<std::string> fates;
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
  // Records as recorded, encoded compactly (encode()/decode(): about 55 bytes a record
  // instead of a 160-byte TraceRecord; every byte goes from one CPU's cache to the other's).
  struct Chunk {
    std::unique_ptr<char[]> bytes;  // written without the zero-filling a std::string would do
    std::size_t size = 0, capacity = 0;
    std::size_t records = 0;
    bool commit = false;  // commit after this chunk
    char* tail(std::size_t n);  // room for n more bytes at bytes[size]
  };
  static constexpr std::size_t kChunkBytes = 64 * 1024, kChunkRecords = 2048, kMaxQueuedChunks = 64;
  static constexpr std::size_t kCacheLine = 128;  // two lines: the adjacent-line prefetcher pairs them

  void do_record(const TraceRecord& r) override;
  void submit(bool commit);
  void rethrow_if_failed();
  void writer_loop();
  void writer_failed();
  void setup(const RunInfo& info);  // schema, metadata, prepared statements
  void write_chunk(const Chunk& c);
  void write_row(const TraceRecord& r, std::string_view blob);
  void commit_batch();

  // Rows wait in these buffers, one per table, and go in through one
  // INSERT ... SELECT from the buffer (Database::attach_rows) per chunk: no parameter is
  // bound, one statement runs per table and chunk. Broadcast payloads point into the chunk
  // being written: write_chunk() empties the buffers before the chunk is released, but for
  // an open broadcast, whose payload drain_all() copies out.
  struct RecordRow {
    std::int64_t seq;
    TraceRecord r;
  };
  struct BroadcastRow {
    std::int64_t seq, t_ns, id, size;
    std::int32_t src;
    MessageLabel label;
    std::string_view payload;
    std::uint32_t decisions_at = 0, decisions_size = 0;  // its JSON in decisions_ (empty: NULL)
  };
  struct ReceptionRow {
    std::int64_t seq, tx_seq, delay_ns;
    std::int32_t dst, fate;
  };
  struct StateRow {
    std::int64_t seq, t_ns;
    std::int32_t robot;
    double v[5];
  };
  struct AdmmRow {
    std::int64_t seq, t_ns, cycle, iteration, solver_iterations, status;
    std::int32_t robot;
    double primal, dual, cost, wall;
  };
  struct FieldRow {
    int ix, iy;
    double x, y, phi;
  };
  template <class Row>
  struct Buffer final : RowSource {
    const EventLogWriter* w = nullptr;
    std::vector<Row> rows;
    std::unique_ptr<Statement> insert;
    std::size_t size() const override { return rows.size(); }
    void column(std::size_t row, int col, Cell& out) const override;
  };
  template <class Row>
  void attach(Buffer<Row>& b, const std::string& table, const std::string& columns);
  template <class Row>
  static void drain(Buffer<Row>& b);
  void drain_all();
  void clear_buffers();
  bool route_message(std::int64_t seq, const TraceRecord& r, std::string_view blob);

  // The latest broadcasts by id (a direct-mapped cache): a msg.rx record is stored as a
  // decision (in its broadcast's row, or in arrivals) only if its broadcast is here and it
  // repeats the broadcast's fields; otherwise it goes whole to records.
  struct SentMessage {
    std::int64_t id_plus_1, seq, t_ns, label;  // all zero: an empty slot
    std::int32_t size, src;
  };
  static constexpr std::size_t kSentCache = 1 << 13;
  struct Free {
    void operator()(void* p) const;
  };
  // Writer side from here (the recording side reads the object's first line, its vtable
  // pointer, on every record: no writer-side field may share that line).
  alignas(kCacheLine) std::unique_ptr<SentMessage[], Free> sent_;  // calloc'ed: pages mapped as first used
  std::int64_t last_id_ = -1;
  std::vector<std::string> fates_;

  Database db_;
  std::unique_ptr<Statement> ins_topo_;
  Buffer<RecordRow> records_;        // writer side, as the rest of this block
  Buffer<BroadcastRow> broadcasts_;
  Buffer<ReceptionRow> arrivals_;
  // The decisions of the buffered broadcasts (BroadcastRow::decisions_*), as JSON text.
  // The last broadcast row is open (takes the decisions that follow it at once) until any
  // other record, or the end of the chunk.
  std::string decisions_;
  bool open_ = false;
  std::int64_t open_next_ = 0;  // the sequence number its next decision must have
  std::string open_payload_, open_decisions_;  // an open broadcast's, carried over a chunk's end
  void close_broadcast();
  void end_of_run();  // writes and commits every row
  Buffer<StateRow> states_;
  Buffer<AdmmRow> admm_;
  Buffer<FieldRow> field_;
  bool set_up_ = false;  // setup() completed
  std::unique_ptr<Transaction> tx_;
  std::size_t batch_rows_, pending_ = 0;  // writer side
  std::uint64_t seq_ = 0;                 // writer side
  std::chrono::steady_clock::time_point last_commit_{};
  static constexpr std::chrono::milliseconds kMinCommitInterval{100};

  // Recording side, on cache lines of its own: the writer thread updates its counters
  // above once per record, and sharing a line with them (false sharing) made every
  // record() a cross-CPU cache miss: about a tenth of the run time.
  alignas(kCacheLine) Chunk current_;
  Mode mode_;
  bool finished_ = false;
  bool broken_ = false;  // the writer failed: record() drops records, flush() and finish() throw
  // Labels (kind, cause) by number, so that a record carries one byte for each. Written by
  // the recording side before the first record that uses a number; read by the writer.
  static constexpr std::size_t kLabels = 250;
  std::array<std::string_view, kLabels> labels_{};
  std::size_t nlabels_ = 0;
  struct LabelSlot {  // labels_ by the address of their text: the fast path of label_id()
    const char* text = nullptr;
    std::size_t size = 0;
    std::uint8_t id = 0;
  };
  std::array<LabelSlot, 64> label_slots_{};
  std::uint8_t label_id(std::string_view s);
  void encode(const TraceRecord& r);
  const char* decode(const char* p, TraceRecord& r) const;

  // Between the two sides.
  alignas(kCacheLine) mutable std::mutex mu_;
  std::condition_variable work_cv_;  // the writer waits for chunks (and polls: kPoll)
  std::condition_variable done_cv_;  // the recording side waits for room, or for the writer to be idle
  static constexpr std::chrono::milliseconds kPoll{2};
  std::deque<Chunk> queue_;
  std::vector<Chunk> spare_;  // written chunks, cleared, for reuse (first use of fresh memory is costly)
  bool busy_ = false, stop_ = false;
  std::exception_ptr error_;
  std::thread thread_;
};

}  // namespace dmpc::eventlog
