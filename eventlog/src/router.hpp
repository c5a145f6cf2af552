#pragma once
// The table router: turns the record stream, in order, into rows of the table of each
// record's kind (trace::table_of, core/trace_kinds.hpp), in batched transactions (COMMIT
// every `batch_rows` rows, and at a chunk's end if a commit was asked for and the last one
// is kMinCommitInterval of wall time old). A record that its table cannot hold exactly
// goes whole to records, so nothing is lost or rounded (docs/EVENTLOG.md).
//
// Receiver decisions made right after their broadcast, at its instant, are stored in the
// broadcast's row as JSON ([[dst, fate], ...]): the last broadcast row is open (takes the
// decisions that follow it at once) until any other record. An open broadcast is carried
// over a chunk's end (its payload and decisions copied out of the chunk), so that where the
// decisions are stored does not depend on where chunks and batches end.
// At level 'states' the message records are counted on the recording side instead, and
// the router stores the counts it is handed (message_counts.hpp); at level 'summary'
// nothing reaches the router, and it writes no field grid.
// Writer side only: every function runs on the thread that writes.
#include <array>
#include <chrono>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "dmpc/eventlog/writer.hpp"
#include "codec.hpp"
#include "message_counts.hpp"
#include "row_buffers.hpp"

namespace dmpc::eventlog {

class TableRouter {
 public:
  TableRouter(Database& db, std::vector<std::string> fates, std::size_t batch_rows, Level level = Level::full);
  // Prepares the statements; the schema must exist.
  void prepare();
  // ids: r's label numbers (codec.hpp), the key of the router's caches by label.
  void write(const TraceRecord& r, LabelIds ids = {});
  // The end of a chunk: every row pointing into it is written (but an open broadcast's).
  void end_chunk(bool commit_asked);
  // Drops the buffered rows and rolls back the batch (after an error).
  void abandon();
  // Closes the open broadcast and commits every row.
  void end_of_run();
  void write_field(const EventLogWriter::FieldGrid& g);
  // Finalizes the statements (after the run's last write).
  void release();

 private:
  static constexpr std::chrono::milliseconds kMinCommitInterval{100};
  bool write_broadcast(std::int64_t seq, const TraceRecord& r);
  bool write_reception(std::int64_t seq, const TraceRecord& r, std::uint8_t fate_label);
  bool write_state(std::int64_t seq, const TraceRecord& r);
  bool write_admm(std::int64_t seq, const TraceRecord& r);
  void write_record(std::int64_t seq, const TraceRecord& r);
  void append_decision(std::int32_t dst, std::size_t fate);
  trace::LogTable table_for(std::string_view kind, std::uint8_t label);
  std::size_t fate_of(std::string_view fate, std::uint8_t label);  // fates_.size(): not a fate
  void close_broadcast();
  void drain_all();
  void commit_batch();

  // The latest broadcasts by id (a direct-mapped cache): a msg.rx record is stored as a
  // decision (in its broadcast's row, or in arrivals) only if its broadcast is here and it
  // repeats the broadcast's fields; otherwise it goes whole to records.
  struct SentMessage {
    std::int64_t id_plus_1, seq, t_ns, label;  // all zero: an empty slot
    std::int32_t size, src;
  };
  static constexpr std::size_t kSentCache = 1 << 13;
  struct Free {
    void operator()(void* p) const { std::free(p); }
  };
  std::unique_ptr<SentMessage[], Free> sent_;  // calloc'ed: pages mapped as first used
  std::int64_t last_id_ = -1;
  std::vector<std::string> fates_;
  Level level_;

  Database& db_;
  std::unique_ptr<Statement> ins_topo_;
  RowBuffer<RecordRow> records_;
  RowBuffer<BroadcastRow> broadcasts_;
  RowBuffer<ArrivalRow> arrivals_;
  RowBuffer<StateRow> states_;
  RowBuffer<AdmmRow> admm_;
  RowBuffer<FieldRow> field_;
  RowBuffer<CountRow> count_rows_;
  std::string decisions_;  // the buffered broadcasts' decisions (BroadcastRow::decisions_*)
  bool open_ = false;
  std::int64_t open_next_ = 0;  // the sequence number its next decision must have
  std::string open_payload_, open_decisions_;  // an open broadcast's, carried over a chunk's end
  std::unique_ptr<Transaction> tx_;
  std::size_t batch_rows_, pending_ = 0;
  std::uint64_t seq_ = 0;
  std::chrono::steady_clock::time_point last_commit_{};
  // By label number (LabelIds): the table of a kind, the fate of a cause; 0 unknown, else
  // the value + 1. Found by text once per label, not per record.
  std::array<std::uint8_t, 256> table_by_label_{};
  std::array<std::uint8_t, 256> fate_by_label_{};
};

}  // namespace dmpc::eventlog
