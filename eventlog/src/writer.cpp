#include "dmpc/eventlog/writer.hpp"

#include <exception>

#include "codec.hpp"
#include "message_counts.hpp"
#include "pipe.hpp"
#include "router.hpp"
#include "run_metadata.hpp"

namespace dmpc::eventlog {

// The parts, composed: the recording side encodes into the pipe's current chunk; the
// writer side (the pipe's thread, or the caller in inline mode) decodes each chunk and
// routes its records to tables. Writer-side, recording-side and shared fields sit on cache
// lines of their own (see pipe.hpp).
class EventLogWriter::Impl {
 public:
  Impl(const std::string& path, const RunInfo& info, std::size_t batch_rows, Mode mode);
  void record(const TraceRecord& r) {
    if (finished_ || broken_ || level_ == Level::summary) return;
    if (level_ == Level::states && counted(r)) return;
    encode(r);
  }
  void encode(const TraceRecord& r) {
    codec_.encode(r, pipe_.current());
    if (!pipe_.current().full()) return;
    // A writer error is not thrown from here, inside whatever simulation process emitted
    // the record: recording stops, and the next flush() or finish() throws it.
    try {
      hand_over(false);
    } catch (const std::exception&) {
      broken_ = true;
    }
  }
  // The one way the current chunk reaches the pipe: with the codec's staged bytes in it.
  void hand_over(bool commit) {
    codec_.flush(pipe_.current());
    pipe_.submit(commit);
  }
  void flush();
  void wait_idle();
  void write_field(const FieldGrid& g);
  void finish(RunEnd end);
  bool finished() const { return finished_; }
  std::optional<std::chrono::system_clock::time_point> started_at;  // set_started_at()
  const std::string& path() const { return db_.path(); }

 private:
  void setup(const RunInfo& info);
  bool counted(const TraceRecord& r);
  void hand_over_counts(bool all);
  void write_chunk(const Chunk& c);
  std::exception_ptr stop_writer();

  // Writer side.
  Database db_;
  TableRouter router_;
  bool set_up_ = false;  // setup() completed
  // Recording side.
  alignas(kCacheLine) Codec codec_;
  Level level_;
  MessageCounts counts_;     // 'states': the message records, counted here
  std::int64_t skipped_ = 0;  // counted since the last record handed over
  std::vector<CountRow> taken_;
  bool finished_ = false;
  bool broken_ = false;  // the writer failed: record() drops records, flush() and finish() throw
  Pipe pipe_;            // last: its thread stops before the rest is destroyed
};

EventLogWriter::Impl::Impl(const std::string& path, const RunInfo& info, std::size_t batch_rows, Mode mode)
    : db_(path, Database::Mode::create), router_(db_, info.fates, batch_rows, info.level), level_(info.level),
      counts_(info.fates),
      pipe_(mode == Mode::background, [this](const Chunk& c) { write_chunk(c); }) {
  // The file was opened (or refused) above. In background mode the schema and the run's
  // metadata are written by the writer thread while the run starts; an error there
  // reaches the next flush() or finish().
  if (mode == Mode::inline_) setup(info);
  else pipe_.start([this, info] { setup(info); });
}

void EventLogWriter::Impl::setup(const RunInfo& info) {
  write_run_start(db_, info);
  router_.prepare();
  set_up_ = true;
  db_.remove_replaced();
}

// 'states': a message record that fits a count is counted; before any other record, the
// writer is told how many sequence numbers the counted ones took, and handed the counts
// of the cycles that are over.
bool EventLogWriter::Impl::counted(const TraceRecord& r) {
  const bool tx = trace::same_text(r.kind, trace::MsgTx::kName);
  if ((tx || trace::same_text(r.kind, trace::MsgRx::kName)) && (tx ? counts_.add_tx(r) : counts_.add_rx(r))) {
    ++skipped_;
    return true;
  }
  if (trace::same_text(r.kind, trace::AirFrame::kName)) {  // summed per period in channel.sample, which is kept
    ++skipped_;
    return true;
  }
  if (skipped_ > 0) {
    TraceRecord skip;
    skip.kind = kSkipped;
    skip.a = skipped_;
    skipped_ = 0;
    encode(skip);
  }
  if (counts_.settled()) hand_over_counts(false);
  return false;
}

void EventLogWriter::Impl::hand_over_counts(bool all) {
  taken_.clear();
  counts_.take(taken_, all);
  for (const CountRow& c : taken_)
    if (!broken_) encode(count_record(c));
}

void EventLogWriter::Impl::write_chunk(const Chunk& c) {
  try {
    const char* p = c.bytes.get();
    TraceRecord r;
    LabelIds ids;
    for (std::size_t i = 0; i < c.records; ++i) {
      p = codec_.decode(p, r, ids);
      router_.write(r, ids);
    }
    router_.end_chunk(c.commit);
  } catch (...) {
    router_.abandon();
    throw;
  }
}

void EventLogWriter::Impl::flush() {
  if (finished_) return;
  if (broken_) pipe_.rethrow_if_failed();
  hand_over(true);
}

void EventLogWriter::Impl::wait_idle() {
  flush();
  pipe_.wait_idle();
}

void EventLogWriter::Impl::write_field(const FieldGrid& g) {
  if (finished_) return;
  if (level_ == Level::states && !broken_) hand_over_counts(true);
  wait_idle();  // the writer thread is idle and waits: this thread may use the connection
  router_.end_of_run();
  db_.exec("PRAGMA wal_autocheckpoint=0");  // one checkpoint at the end: finish()
  router_.write_field(g);
}

// Writes what is pending and joins the writer thread; returns the writer's error, if any.
std::exception_ptr EventLogWriter::Impl::stop_writer() {
  std::exception_ptr failure;
  if (level_ == Level::states && !broken_) hand_over_counts(true);  // the skipped tail needs no record: nothing follows
  try {
    wait_idle();
  } catch (...) {
    failure = std::current_exception();
  }
  finished_ = true;
  pipe_.stop();
  if (!failure && set_up_) {
    try {
      router_.end_of_run();
    } catch (...) {
      failure = std::current_exception();
    }
  }
  return failure;
}

void EventLogWriter::Impl::finish(RunEnd end) {
  if (finished_) return;
  const std::exception_ptr failure = stop_writer();
  if (!set_up_) {  // not even the run row exists
    if (failure) std::rethrow_exception(failure);
    return;
  }
  if (failure) {  // the log is incomplete whatever the run did
    end.status = "failed";
    try {
      std::rethrow_exception(failure);
    } catch (const std::exception& e) {
      if (end.error.empty()) end.error = e.what();
    } catch (...) {
    }
  }
  router_.abandon();  // nothing is pending, or it is lost
  db_.exec("PRAGMA wal_autocheckpoint=0");  // one checkpoint, after the indexes
  end.started_at = started_at;
  write_run_end(db_, end);
  if (!failure) db_.exec(schema_indexes());
  router_.release();
  db_.exec("PRAGMA wal_checkpoint(TRUNCATE)");
  // An ended log is one file: out of WAL mode, a reader (which opens it read-only) leaves
  // no -wal and -shm files beside it. If another connection holds the file (a reader
  // during the run), it stays in WAL mode, which every reader handles as well.
  try {
    db_.exec("PRAGMA journal_mode=DELETE");
  } catch (const std::exception&) {
  }
  if (failure) std::rethrow_exception(failure);
}

// The facade.

EventLogWriter::EventLogWriter(const std::string& path, const RunInfo& info, std::size_t batch_rows, Mode mode)
    : impl_(std::make_unique<Impl>(path, info, batch_rows, mode)) {}

EventLogWriter::~EventLogWriter() {
  if (impl_->finished()) return;
  try {
    finish("failed", "the run ended without finishing its log");
  } catch (...) {  // never throw from a destructor; the pipe joins its thread
  }
}

void EventLogWriter::do_record(const TraceRecord& r) { impl_->record(r); }
void EventLogWriter::flush() { impl_->flush(); }
void EventLogWriter::wait_idle() { impl_->wait_idle(); }
void EventLogWriter::write_field(const FieldGrid& g) { impl_->write_field(g); }
void EventLogWriter::finish(const std::string& status, const std::string& error, const std::string& fingerprint,
                            std::uint64_t events, const std::string& summary_json) {
  impl_->finish({status, error, fingerprint, events, summary_json, std::nullopt});
}
const std::string& EventLogWriter::path() const { return impl_->path(); }
void EventLogWriter::set_started_at(std::chrono::system_clock::time_point t) { impl_->started_at = t; }

}  // namespace dmpc::eventlog
