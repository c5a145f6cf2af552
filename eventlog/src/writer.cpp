#include "dmpc/eventlog/writer.hpp"

#include <chrono>
#include <utility>
#include <ctime>

namespace dmpc::eventlog {

namespace {
#include "schema_sql.inc"  // const char kSchemaSql[] (generated from eventlog/schema.sql)

std::string utc_now() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return b;
}
const std::string_view kSchema(kSchemaSql);
const std::size_t kIndexesAt = kSchema.find("\n-- @indexes\n");  // the marker on a line of its own
}  // namespace

std::string_view schema_tables() { return kSchema.substr(0, kIndexesAt); }
std::string_view schema_indexes() { return kSchema.substr(kIndexesAt); }

EventLogWriter::EventLogWriter(const std::string& path, const RunInfo& info, std::size_t batch_rows, Mode mode)
    : db_(path, Database::Mode::create), batch_rows_(batch_rows), mode_(mode) {
  db_.exec("PRAGMA page_size=16384; PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL; PRAGMA foreign_keys=OFF;");
  {
    Transaction t(db_);
    db_.exec(schema_tables());
    Statement run(db_,
                  "INSERT INTO run (id, schema_version, scenario_name, scenario_text, seed, dmpcsim_version, git_revision, "
                  "build_type, compiler, started_at, status, time_unit) VALUES (1, ?, ?, ?, ?, ?, ?, ?, ?, ?, 'running', 'ns')");
    run.bind(1, static_cast<std::int64_t>(kSchemaVersion))
        .bind(2, info.scenario_name)
        .bind(3, info.scenario_text)
        .bind(4, static_cast<std::int64_t>(info.seed))
        .bind(5, std::string_view(DMPC_VERSION))
        .bind(6, std::string_view(DMPC_GIT_REVISION))
        .bind(7, std::string_view(DMPC_BUILD_TYPE))
        .bind(8, std::string_view(DMPC_COMPILER))
        .bind(9, utc_now())
        .run();
    Statement robot(db_, "INSERT INTO robots (robot, x0_m, y0_m, radius_m) VALUES (?, ?, ?, ?)");
    for (std::size_t i = 0; i < info.robots.size(); ++i)
      robot.bind(1, static_cast<std::int64_t>(i)).bind(2, info.robots[i].first).bind(3, info.robots[i].second)
          .bind(4, info.robot_radius).run();
    Statement kind(db_, "INSERT INTO message_kinds (kind, name) VALUES (?, ?)");
    for (const auto& [k, n] : info.message_kinds) kind.bind(1, static_cast<std::int64_t>(k)).bind(2, n).run();
    t.commit();
  }
  ins_event_ = std::make_unique<Statement>(
      db_, "INSERT INTO records (seq, t_ns, kind, robot, peer, a, b, c, d, detail, v0, v1, v2, v3, v4, v5) "
           "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  ins_msg_ = std::make_unique<Statement>(
      db_, "INSERT INTO messages (event_seq, t_ns, id, kind, src, dst, cycle, iteration, t_sent_ns, t_recv_ns, size_bytes, "
           "fate, delay_s, payload) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  {
    std::string sql = "INSERT INTO messages (event_seq, t_ns, id, kind, src, dst, cycle, iteration, t_sent_ns, t_recv_ns, "
                      "size_bytes, fate, delay_s, payload) VALUES ";
    for (std::size_t k = 0; k < kMessageRowsPerInsert; ++k) sql += k ? ", (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)" : "(?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)";
    ins_msgs_ = std::make_unique<Statement>(db_, sql);
  }
  ins_state_ = std::make_unique<Statement>(
      db_, "INSERT INTO states (t_ns, robot, x_m, y_m, theta1, theta2, phi, event_seq) VALUES (?, ?, ?, ?, ?, ?, ?, ?)");
  ins_admm_ = std::make_unique<Statement>(
      db_, "INSERT INTO admm (cycle, iteration, robot, t_ns, primal_residual, dual_residual, cost, status, "
           "solver_iterations, solve_time_s, event_seq) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  ins_topo_ = std::make_unique<Statement>(db_, "INSERT INTO topology (t_ns, kind, a, b, event_seq) VALUES (?, ?, ?, ?, ?)");
  if (mode_ == Mode::background) thread_ = std::thread([this] { writer_loop(); });
}

EventLogWriter::~EventLogWriter() {
  if (!finished_) {
    try {
      finish("failed", "the run ended without finishing its log");
    } catch (...) {  // never throw from a destructor
    }
  }
  if (thread_.joinable()) {  // finish() threw before joining
    {
      std::lock_guard lk(mu_);
      stop_ = true;
      queue_.clear();
    }
    cv_.notify_all();
    thread_.join();
  }
}

void EventLogWriter::do_record(const TraceRecord& r) {
  if (finished_) return;
  Chunk& c = current_;
  if (c.records.empty()) {
    c.records.reserve(kChunkRecords);
    c.blobs.reserve(kChunkRecords);
  }
  c.records.push_back(r);
  c.blobs.emplace_back(static_cast<std::uint32_t>(c.bytes.size()), static_cast<std::uint32_t>(r.blob.size()));
  c.records.back().blob = {};  // r.blob is valid only during this call; the copy lives in c.bytes
  c.bytes.append(r.blob);
  if (c.records.size() >= kChunkRecords) submit(false);
}

void EventLogWriter::rethrow_if_failed() {
  std::lock_guard lk(mu_);
  if (error_) std::rethrow_exception(error_);
}

void EventLogWriter::submit(bool commit) {
  current_.commit = commit;
  if (mode_ == Mode::inline_) {
    rethrow_if_failed();
    try {
      write_chunk(current_);
    } catch (...) {
      std::lock_guard lk(mu_);
      error_ = std::current_exception();
      throw;
    }
    current_ = Chunk{};
    return;
  }
  {
    std::unique_lock lk(mu_);
    cv_.wait(lk, [this] { return queue_.size() < kMaxQueuedChunks || error_; });
    if (error_) std::rethrow_exception(error_);
    queue_.push_back(std::move(current_));
    current_ = Chunk{};
    if (!spare_.empty()) {  // a chunk the writer is done with: its memory is already mapped
      current_ = std::move(spare_.back());
      spare_.pop_back();
    }
  }
  cv_.notify_all();
}

void EventLogWriter::writer_loop() {
  for (;;) {
    Chunk c;
    {
      std::unique_lock lk(mu_);
      cv_.wait(lk, [this] { return !queue_.empty() || stop_; });
      if (queue_.empty()) return;  // stop_ and drained
      c = std::move(queue_.front());
      queue_.pop_front();
      busy_ = true;
    }
    try {
      write_chunk(c);
    } catch (...) {
      std::lock_guard lk(mu_);
      error_ = std::current_exception();
      queue_.clear();
      busy_ = false;
      cv_.notify_all();
      return;
    }
    c.records.clear();
    c.blobs.clear();
    c.bytes.clear();
    c.commit = false;
    {
      std::lock_guard lk(mu_);
      busy_ = false;
      if (spare_.size() < 4) spare_.push_back(std::move(c));
    }
    cv_.notify_all();
  }
}

void EventLogWriter::flush() {
  if (finished_) return;
  submit(true);
}

void EventLogWriter::wait_idle() {
  flush();
  if (mode_ == Mode::inline_) return;
  std::unique_lock lk(mu_);
  cv_.wait(lk, [this] { return (queue_.empty() && !busy_) || error_; });
  if (error_) std::rethrow_exception(error_);
}

// Binds one message row at parameter offset `o` (14 parameters).
void EventLogWriter::bind_message(Statement& s, int o, const MessageRow& row) {
  const TraceRecord& r = *row.r;
  const MessageLabel m = MessageLabel::unpack(r.b);
  const std::int64_t t = r.t.ns();
  s.bind(o + 1, row.seq).bind(o + 2, t).bind(o + 3, r.a).bind(o + 4, static_cast<std::int64_t>(m.kind));
  s.bind(o + 5, static_cast<std::int64_t>(r.node)).bind(o + 7, static_cast<std::int64_t>(m.cycle));
  s.bind(o + 8, static_cast<std::int64_t>(m.iteration)).bind(o + 11, r.c);
  if (r.kind == "msg.tx") {
    s.bind_null(o + 6).bind(o + 9, t).bind_null(o + 10).bind_static(o + 12, std::string_view("sent")).bind_null(o + 13);
    s.bind_blob(o + 14, row.blob);
  } else {
    s.bind(o + 6, static_cast<std::int64_t>(r.peer)).bind(o + 9, r.d);
    if (r.nv == 1) s.bind(o + 10, t).bind(o + 13, r.v[0]); else s.bind_null(o + 10).bind_null(o + 13);
    s.bind_static(o + 12, r.cause).bind_null(o + 14);
  }
}

// Writes the buffered message rows: whole groups through the multi-row INSERT (one
// statement execution per kMessageRowsPerInsert rows is markedly cheaper than one per row),
// the rest one by one. Row order does not matter: event_seq is the primary key.
void EventLogWriter::write_messages() {
  std::size_t i = 0;
  for (; i + kMessageRowsPerInsert <= msg_rows_.size(); i += kMessageRowsPerInsert) {
    for (std::size_t k = 0; k < kMessageRowsPerInsert; ++k) bind_message(*ins_msgs_, static_cast<int>(14 * k), msg_rows_[i + k]);
    ins_msgs_->run();
  }
  for (; i < msg_rows_.size(); ++i) {
    bind_message(*ins_msg_, 0, msg_rows_[i]);
    ins_msg_->run();
  }
  msg_rows_.clear();
}

void EventLogWriter::commit_batch() {
  write_messages();
  if (tx_) {
    tx_->commit();
    tx_.reset();
  }
  pending_ = 0;
}

void EventLogWriter::write_chunk(const Chunk& c) {
  try {
    for (std::size_t i = 0; i < c.records.size(); ++i) {
      const auto [off, size] = c.blobs[i];
      write_row(c.records[i], std::string_view(c.bytes).substr(off, size));
    }
    write_messages();  // the buffered rows point into this chunk
    if (c.commit) commit_batch();
  } catch (...) {
    msg_rows_.clear();
    tx_.reset();  // rolls back the partial batch
    throw;
  }
}

namespace {
// Whether the messages table holds every field of a message record, so that the events
// view rebuilds it exactly; a record that does not fit goes to records like any other.
bool fits_messages(const TraceRecord& r) {
  if (MessageLabel::unpack(r.b).packed() != r.b || r.node < 0) return false;
  if (r.kind == "msg.tx") return r.peer < 0 && r.d == 0 && r.cause.empty() && r.nv == 0;
  if (r.kind == "msg.rx") return r.peer >= 0 && !r.cause.empty() && r.nv == (r.cause == "delivered" ? 1 : 0);
  return false;
}
}  // namespace

void EventLogWriter::write_row(const TraceRecord& r, std::string_view blob) {
  if (!tx_) tx_ = std::make_unique<Transaction>(db_);
  const auto seq = static_cast<std::int64_t>(seq_++);
  const std::int64_t t = r.t.ns();
  if (fits_messages(r)) {
    msg_rows_.push_back({&r, seq, blob});
    if (msg_rows_.size() == kMessageRowsPerInsert) write_messages();
    if (++pending_ >= batch_rows_) commit_batch();
    return;
  }
  Statement& e = *ins_event_;
  e.bind(1, seq).bind(2, t).bind_static(3, r.kind);
  if (r.node >= 0) e.bind(4, static_cast<std::int64_t>(r.node)); else e.bind_null(4);
  if (r.peer >= 0) e.bind(5, static_cast<std::int64_t>(r.peer)); else e.bind_null(5);
  e.bind(6, r.a).bind(7, r.b).bind(8, r.c).bind(9, r.d);
  if (r.cause.empty()) e.bind_null(10); else e.bind_static(10, r.cause);
  for (int i = 0; i < 6; ++i) {
    if (i < r.nv) e.bind(11 + i, r.v[static_cast<std::size_t>(i)]);
    else e.bind_null(11 + i);
  }
  e.run();
  if (r.kind == "plant.step" && r.nv >= 5) {
    ins_state_->bind(1, t).bind(2, static_cast<std::int64_t>(r.node)).bind(3, r.v[0]).bind(4, r.v[1]).bind(5, r.v[2])
        .bind(6, r.v[3]).bind(7, r.v[4]).bind(8, seq).run();
  } else if (r.kind == "admm.iter" && r.nv >= 4) {
    Statement& s = *ins_admm_;
    s.bind(1, r.a).bind(2, r.b).bind(3, static_cast<std::int64_t>(r.node)).bind(4, t).bind(5, r.v[0]).bind(6, r.v[1]);
    s.bind(7, r.v[2]).bind(8, static_cast<std::int64_t>(r.v[3])).bind(9, r.c);
    if (r.wall >= 0) s.bind(10, r.wall); else s.bind_null(10);
    s.bind(11, seq).run();
  } else if (r.kind == "topology") {
    Statement& s = *ins_topo_;
    s.bind(1, t).bind_static(2, r.cause);
    if (r.node >= 0) s.bind(3, static_cast<std::int64_t>(r.node)); else s.bind_null(3);
    if (r.peer >= 0) s.bind(4, static_cast<std::int64_t>(r.peer)); else s.bind_null(4);
    s.bind(5, seq).run();
  }
  if (++pending_ >= batch_rows_) commit_batch();
}

void EventLogWriter::write_field(const FieldGrid& g) {
  if (finished_) return;
  wait_idle();  // the writer thread is idle and waits: this thread may use the connection
  commit_batch();
  Transaction t(db_);
  Statement s(db_, "INSERT INTO field_grid (ix, iy, x_m, y_m, phi) VALUES (?, ?, ?, ?, ?)");
  for (int iy = 0; iy < g.ny; ++iy)
    for (int ix = 0; ix < g.nx; ++ix)
      s.bind(1, static_cast<std::int64_t>(ix)).bind(2, static_cast<std::int64_t>(iy)).bind(3, g.x0 + ix * g.dx)
          .bind(4, g.y0 + iy * g.dy).bind(5, g.values[static_cast<std::size_t>(iy * g.nx + ix)]).run();
  t.commit();
}

void EventLogWriter::finish(const std::string& status, const std::string& error, const std::string& fingerprint,
                            std::uint64_t events, const std::string& summary_json) {
  if (finished_) return;
  std::exception_ptr failure;
  try {
    wait_idle();
  } catch (...) {
    failure = std::current_exception();
  }
  finished_ = true;
  if (thread_.joinable()) {
    {
      std::lock_guard lk(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  const bool broken = failure != nullptr;
  std::string final_status = status, final_error = error;
  if (broken) {  // the log is incomplete whatever the run did
    final_status = "failed";
    try {
      std::rethrow_exception(failure);
    } catch (const std::exception& e) {
      if (final_error.empty()) final_error = e.what();
    } catch (...) {
    }
  }
  tx_.reset();
  Transaction t(db_);
  Statement up(db_, "UPDATE run SET status = ?, error = ?, ended_at = ?, fingerprint = ?, events = ?, summary_json = ? WHERE id = 1");
  up.bind(1, final_status);
  if (final_error.empty()) up.bind_null(2); else up.bind(2, final_error);
  up.bind(3, utc_now());
  if (fingerprint.empty()) up.bind_null(4); else up.bind(4, fingerprint);
  up.bind(5, static_cast<std::int64_t>(events));
  if (summary_json.empty()) up.bind_null(6); else up.bind(6, summary_json);
  up.run();
  t.commit();
  if (!broken) db_.exec(schema_indexes());
  ins_event_.reset();
  ins_msg_.reset();
  ins_msgs_.reset();
  ins_state_.reset();
  ins_admm_.reset();
  ins_topo_.reset();
  db_.exec("PRAGMA wal_checkpoint(TRUNCATE)");
  if (failure) std::rethrow_exception(failure);
}

}  // namespace dmpc::eventlog
