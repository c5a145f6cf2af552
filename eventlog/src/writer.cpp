#include "dmpc/eventlog/writer.hpp"

#include <chrono>
#include <cstdlib>
#include <algorithm>
#include <cmath>
#include <charconv>
#include <cstring>
#include <cstdint>
#include <new>
#include <optional>
#include <type_traits>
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

void EventLogWriter::Free::operator()(void* p) const { std::free(p); }

EventLogWriter::EventLogWriter(const std::string& path, const RunInfo& info, std::size_t batch_rows, Mode mode)
    : db_(path, Database::Mode::create), batch_rows_(batch_rows), mode_(mode) {
  fates_ = info.fates;
  sent_.reset(static_cast<SentMessage*>(std::calloc(kSentCache, sizeof(SentMessage))));
  if (!sent_) throw std::bad_alloc();
  if (mode_ == Mode::inline_) {
    setup(info);
    return;
  }
  // The file was opened (or refused) above; the schema and the run's metadata are written
  // by the writer thread while the run starts. An error there reaches the next flush() or
  // finish().
  busy_ = true;
  thread_ = std::thread([this, info] {
    try {
      setup(info);
    } catch (...) {
      writer_failed();
      return;
    }
    {
      std::lock_guard lk(mu_);
      busy_ = false;
    }
    done_cv_.notify_all();
    writer_loop();
  });
}

// On the writer thread, in a catch block: keeps the error for the recording side and stops.
void EventLogWriter::writer_failed() {
  {
    std::lock_guard lk(mu_);
    error_ = std::current_exception();
    queue_.clear();
    busy_ = false;
  }
  done_cv_.notify_all();
}

void EventLogWriter::setup(const RunInfo& info) {
  db_.exec("PRAGMA page_size=16384; PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL; PRAGMA foreign_keys=OFF; "
           "PRAGMA wal_autocheckpoint=64;");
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
    Statement fate(db_, "INSERT INTO fates (fate, name) VALUES (?, ?)");
    for (std::size_t i = 0; i < info.fates.size(); ++i) fate.bind(1, static_cast<std::int64_t>(i)).bind(2, info.fates[i]).run();
    t.commit();
  }
  attach(records_, "records", "seq, t_ns, kind, robot, peer, a, b, c, d, detail, v0, v1, v2, v3, v4, v5");
  attach(broadcasts_, "broadcasts", "event_seq, id, t_ns, kind, src, cycle, iteration, size_bytes, payload, decisions");
  attach(arrivals_, "arrivals", "event_seq, tx_seq, dst, fate, delay_ns");
  attach(states_, "states", "event_seq, t_ns, robot, x_m, y_m, theta1, theta2, phi");
  attach(admm_, "admm", "cycle, iteration, robot, event_seq, t_ns, primal_residual, dual_residual, cost, status, "
                        "solver_iterations, solve_time_s");
  attach(field_, "field_grid", "ix, iy, x_m, y_m, phi");
  ins_topo_ = std::make_unique<Statement>(db_, "INSERT INTO topology (t_ns, kind, a, b, event_seq) VALUES (?, ?, ?, ?, ?)");
  set_up_ = true;
  db_.remove_replaced();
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
    work_cv_.notify_all();
    thread_.join();
  }
}

namespace {
// The encoding of a record in a chunk: kind, cause (label numbers, or kInline: a
// string_view follows at the end; cause kEmpty), flags, nv, then t and the fields the
// flags name, nv values, the wall time, the blob (size and bytes), the inline labels.
enum : std::uint8_t { kNode = 1, kPeer = 2, kA = 4, kB = 8, kC = 16, kD = 32, kWall = 64, kBlob = 128 };
constexpr std::uint8_t kInline = 254, kEmpty = 255;
template <class T>
char* put(char* p, const T& v) {
  std::memcpy(p, &v, sizeof v);
  return p + sizeof v;
}
template <class T>
const char* get(const char* p, T& v) {
  std::memcpy(&v, p, sizeof v);
  return p + sizeof v;
}
}  // namespace

std::uint8_t EventLogWriter::label_id(std::string_view s) {
  LabelSlot& slot = label_slots_[(reinterpret_cast<std::uintptr_t>(s.data()) >> 3) % label_slots_.size()];
  if (slot.text == s.data() && slot.size == s.size()) return slot.id;
  std::uint8_t id = kInline;
  for (std::size_t i = 0; i < nlabels_ && id == kInline; ++i)
    if (labels_[i].data() == s.data() && labels_[i].size() == s.size()) id = static_cast<std::uint8_t>(i);
  if (id == kInline && nlabels_ < kLabels) {
    labels_[nlabels_] = s;
    id = static_cast<std::uint8_t>(nlabels_++);
  }
  if (id != kInline) slot = {s.data(), s.size(), id};
  return id;
}

char* EventLogWriter::Chunk::tail(std::size_t n) {
  if (size + n > capacity) {
    const std::size_t cap = std::max(size + n, std::max<std::size_t>(2 * capacity, kChunkBytes + 1024));
    auto grown = std::make_unique_for_overwrite<char[]>(cap);
    if (size) std::memcpy(grown.get(), bytes.get(), size);
    bytes = std::move(grown);
    capacity = cap;
  }
  return bytes.get() + size;
}

void EventLogWriter::encode(const TraceRecord& r) {
  constexpr std::size_t kMaxFixed = 4 + 8 + 2 * 4 + 4 * 8 + 6 * 8 + 8 + 4 + 2 * 16;
  Chunk& c = current_;
  char* const buf = c.tail(kMaxFixed + r.blob.size());
  const std::uint8_t kind = label_id(r.kind), cause = r.cause.empty() ? kEmpty : label_id(r.cause);
  std::uint8_t flags = 0;
  char* p = buf + 4;
  p = put(p, r.t.ns());
  if (r.node != -1) flags |= kNode, p = put(p, r.node);
  if (r.peer != -1) flags |= kPeer, p = put(p, r.peer);
  if (r.a) flags |= kA, p = put(p, r.a);
  if (r.b) flags |= kB, p = put(p, r.b);
  if (r.c) flags |= kC, p = put(p, r.c);
  if (r.d) flags |= kD, p = put(p, r.d);
  const std::uint8_t nv = std::min<std::uint8_t>(r.nv, 6);
  for (std::size_t i = 0; i < nv; ++i) p = put(p, r.v[i]);
  if (r.wall >= 0) flags |= kWall, p = put(p, r.wall);
  if (!r.blob.empty()) flags |= kBlob, p = put(p, static_cast<std::uint32_t>(r.blob.size()));
  if (kind == kInline) p = put(p, r.kind);
  if (cause == kInline) p = put(p, r.cause);
  buf[0] = static_cast<char>(kind);
  buf[1] = static_cast<char>(cause);
  buf[2] = static_cast<char>(flags);
  buf[3] = static_cast<char>(nv);
  if (!r.blob.empty()) std::memcpy(p, r.blob.data(), r.blob.size());
  c.size += static_cast<std::size_t>(p - buf) + r.blob.size();
  ++c.records;
}

const char* EventLogWriter::decode(const char* p, TraceRecord& r) const {
  const auto kind = static_cast<std::uint8_t>(p[0]), cause = static_cast<std::uint8_t>(p[1]);
  const auto flags = static_cast<std::uint8_t>(p[2]);
  r = TraceRecord{};
  r.nv = static_cast<std::uint8_t>(p[3]);
  p += 4;
  std::int64_t t = 0;
  p = get(p, t);
  r.t = Time::from_ns(t);
  if (flags & kNode) p = get(p, r.node);
  if (flags & kPeer) p = get(p, r.peer);
  if (flags & kA) p = get(p, r.a);
  if (flags & kB) p = get(p, r.b);
  if (flags & kC) p = get(p, r.c);
  if (flags & kD) p = get(p, r.d);
  for (std::size_t i = 0; i < r.nv; ++i) p = get(p, r.v[i]);
  if (flags & kWall) p = get(p, r.wall);
  std::uint32_t blob = 0;
  if (flags & kBlob) p = get(p, blob);
  if (kind == kInline) p = get(p, r.kind); else r.kind = labels_[kind];
  if (cause == kInline) p = get(p, r.cause); else if (cause != kEmpty) r.cause = labels_[cause];
  r.blob = std::string_view(p, blob);
  return p + blob;
}

void EventLogWriter::do_record(const TraceRecord& r) {
  if (finished_ || broken_) return;
  encode(r);
  if (current_.size >= kChunkBytes || current_.records >= kChunkRecords) {
    // A writer error is not thrown from here, inside whatever simulation process emitted
    // the record: recording stops, and the next flush() or finish() throws it.
    try {
      submit(false);
    } catch (const std::exception&) {
      broken_ = true;
    }
  }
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
    current_.size = 0;
    current_.records = 0;
    current_.commit = false;
    return;
  }
  bool wake = false;
  {
    std::unique_lock lk(mu_);
    done_cv_.wait(lk, [this] { return queue_.size() < kMaxQueuedChunks || error_; });
    if (error_) std::rethrow_exception(error_);
    queue_.push_back(std::move(current_));
    wake = queue_.size() >= kMaxQueuedChunks / 2;
    current_ = Chunk{};
    if (!spare_.empty()) {  // a chunk the writer is done with: its memory is already mapped
      current_ = std::move(spare_.back());
      spare_.pop_back();
    }
  }
  // No wake-up: the writer polls (see writer_loop), unless the queue fills.
  if (wake) work_cv_.notify_one();
}

void EventLogWriter::writer_loop() {
  for (;;) {
    Chunk c;
    {
      std::unique_lock lk(mu_);
      // Polling every kPoll instead of a wake-up per chunk: on a virtual machine, waking a
      // thread on the other CPU costs the simulation thread tens of microseconds per chunk.
      while (queue_.empty() && !stop_) work_cv_.wait_for(lk, kPoll);
      if (queue_.empty()) return;  // stop_ and drained
      c = std::move(queue_.front());
      queue_.pop_front();
      busy_ = true;
    }
    try {
      write_chunk(c);
    } catch (...) {
      writer_failed();
      return;
    }
    c.size = 0;
    c.records = 0;
    c.commit = false;
    {
      std::lock_guard lk(mu_);
      busy_ = false;
      spare_.push_back(std::move(c));  // at most kMaxQueuedChunks + 2 chunks exist
    }
    done_cv_.notify_all();  // no system call unless someone waits
  }
}

void EventLogWriter::flush() {
  if (finished_) return;
  if (broken_) rethrow_if_failed();
  submit(true);
}

void EventLogWriter::wait_idle() {
  flush();
  if (mode_ == Mode::inline_) return;
  work_cv_.notify_one();
  std::unique_lock lk(mu_);
  done_cv_.wait(lk, [this] { return (queue_.empty() && !busy_) || error_; });
  if (error_) std::rethrow_exception(error_);
}

template <class Row>
void EventLogWriter::attach(Buffer<Row>& b, const std::string& table, const std::string& columns) {
  const std::string source = "dmpc_rows_" + table;
  b.w = this;
  db_.attach_rows(source, columns, &b);
  // OR ROLLBACK: a failing row ends the whole transaction (as any error does here), so
  // SQLite keeps no statement journal to undo the statement alone. With the default (OR
  // ABORT) it copied every page it changed to a temporary file first: 35 MB of writes
  // for the paper run's 9 MB log.
  b.insert = std::make_unique<Statement>(db_, "INSERT OR ROLLBACK INTO " + table + " (" + columns + ") SELECT * FROM " + source);
  b.rows.reserve(kChunkRecords);
}

template <>
void EventLogWriter::Buffer<EventLogWriter::RecordRow>::column(std::size_t i, int c, Cell& o) const {
  const TraceRecord& r = rows[i].r;
  switch (c) {
    case 0: o.set(rows[i].seq); break;
    case 1: o.set(r.t.ns()); break;
    case 2: o.set_static_text(r.kind); break;
    case 3: if (r.node >= 0) o.set(static_cast<std::int64_t>(r.node)); else o.set_null(); break;
    case 4: if (r.peer >= 0) o.set(static_cast<std::int64_t>(r.peer)); else o.set_null(); break;
    case 5: o.set(r.a); break;
    case 6: o.set(r.b); break;
    case 7: o.set(r.c); break;
    case 8: o.set(r.d); break;
    case 9: if (r.cause.empty()) o.set_null(); else o.set_static_text(r.cause); break;
    default: if (c - 10 < r.nv) o.set(r.v[static_cast<std::size_t>(c - 10)]); else o.set_null();
  }
}

template <>
void EventLogWriter::Buffer<EventLogWriter::BroadcastRow>::column(std::size_t i, int c, Cell& o) const {
  const BroadcastRow& r = rows[i];
  switch (c) {
    case 0: o.set(r.seq); break;
    case 1: o.set(r.id); break;
    case 2: o.set(r.t_ns); break;
    case 3: o.set(static_cast<std::int64_t>(r.label.kind)); break;
    case 4: o.set(static_cast<std::int64_t>(r.src)); break;
    case 5: o.set(static_cast<std::int64_t>(r.label.cycle)); break;
    case 6: o.set(static_cast<std::int64_t>(r.label.iteration)); break;
    case 7: o.set(r.size); break;
    case 8: o.set_static_blob(r.payload); break;
    default:
      if (r.decisions_size == 0) o.set_null();
      else o.set_static_text(std::string_view(w->decisions_).substr(r.decisions_at, r.decisions_size));
  }
}

template <>
void EventLogWriter::Buffer<EventLogWriter::ReceptionRow>::column(std::size_t i, int c, Cell& o) const {
  const ReceptionRow& r = rows[i];
  switch (c) {
    case 0: o.set(r.seq); break;
    case 1: o.set(r.tx_seq); break;
    case 2: o.set(static_cast<std::int64_t>(r.dst)); break;
    case 3: o.set(static_cast<std::int64_t>(r.fate)); break;
    default: o.set(r.delay_ns);
  }
}

template <>
void EventLogWriter::Buffer<EventLogWriter::StateRow>::column(std::size_t i, int c, Cell& o) const {
  const StateRow& r = rows[i];
  switch (c) {
    case 0: o.set(r.seq); break;
    case 1: o.set(r.t_ns); break;
    case 2: o.set(static_cast<std::int64_t>(r.robot)); break;
    default: o.set(r.v[c - 3]);
  }
}

template <>
void EventLogWriter::Buffer<EventLogWriter::AdmmRow>::column(std::size_t i, int c, Cell& o) const {
  const AdmmRow& r = rows[i];
  switch (c) {
    case 0: o.set(r.cycle); break;
    case 1: o.set(r.iteration); break;
    case 2: o.set(static_cast<std::int64_t>(r.robot)); break;
    case 3: o.set(r.seq); break;
    case 4: o.set(r.t_ns); break;
    case 5: o.set(r.primal); break;
    case 6: o.set(r.dual); break;
    case 7: o.set(r.cost); break;
    case 8: o.set(r.status); break;
    case 9: o.set(r.solver_iterations); break;
    default: if (r.wall >= 0) o.set(r.wall); else o.set_null();
  }
}

// Inserts a buffer's rows with one statement. Row order does not matter: every table's
// primary key is the record's sequence number.
template <class Row>
void EventLogWriter::drain(Buffer<Row>& b) {
  if (b.rows.empty()) return;
  b.insert->run();
  b.rows.clear();
}

void EventLogWriter::close_broadcast() {
  if (!open_) return;
  open_ = false;
  BroadcastRow& b = broadcasts_.rows.back();
  if (b.decisions_size == 0) return;
  decisions_ += ']';
  ++b.decisions_size;
}

// Writes every buffered row but an open broadcast's, which is carried over (its payload
// and decisions copied out of the chunk), so that where the decisions are stored does not
// depend on where chunks and batches end. end_of_run() closes it.
void EventLogWriter::drain_all() {
  std::optional<BroadcastRow> carry;
  if (open_) {
    carry = broadcasts_.rows.back();
    broadcasts_.rows.pop_back();
    open_decisions_.assign(decisions_, carry->decisions_at, carry->decisions_size);
  }
  drain(records_);
  drain(broadcasts_);  // may read open_payload_ (a row carried before): only now may it change
  decisions_.clear();
  drain(arrivals_);
  drain(states_);
  drain(admm_);
  if (carry) {
    if (carry->payload.data() != open_payload_.data()) open_payload_.assign(carry->payload);  // out of the chunk
    carry->payload = open_payload_;
    carry->decisions_at = 0;
    decisions_ = open_decisions_;
    broadcasts_.rows.push_back(*carry);
  }
}

void EventLogWriter::end_of_run() {
  close_broadcast();
  commit_batch();
}

void EventLogWriter::clear_buffers() {
  records_.rows.clear();
  broadcasts_.rows.clear();
  decisions_.clear();
  open_ = false;
  arrivals_.rows.clear();
  states_.rows.clear();
  admm_.rows.clear();
}

void EventLogWriter::commit_batch() {
  drain_all();
  if (tx_) {
    tx_->commit();
    tx_.reset();
  }
  pending_ = 0;
  last_commit_ = std::chrono::steady_clock::now();
}

void EventLogWriter::write_chunk(const Chunk& c) {
  try {
    const char* p = c.bytes.get();
    TraceRecord r;
    for (std::size_t i = 0; i < c.records; ++i) {
      p = decode(p, r);
      write_row(r, r.blob);
    }
    drain_all();  // the buffered rows point into this chunk
    // A flush asks for a commit, granted at most every kMinCommitInterval of wall time:
    // each commit rewrites the partly filled last page of every table, and a simulated
    // second can take a millisecond. (When commits happen changes only which prefix of
    // the log a crash leaves, never the log.)
    if (c.commit && std::chrono::steady_clock::now() - last_commit_ >= kMinCommitInterval) commit_batch();
  } catch (...) {
    clear_buffers();
    tx_.reset();  // rolls back the partial batch
    throw;
  }
}


// A message record goes to broadcasts or receptions if those tables hold every one of its
// fields, so that the views rebuild it exactly; returns false if it does not fit.
bool EventLogWriter::route_message(std::int64_t seq, const TraceRecord& r, std::string_view blob) {
  if (MessageLabel::unpack(r.b).packed() != r.b || r.node < 0 || r.a < 0) return false;
  const std::int64_t t = r.t.ns();
  if (r.kind == "msg.tx") {
    if (r.peer >= 0 || r.d != 0 || !r.cause.empty() || r.nv != 0 || r.a <= last_id_ || r.a == INT64_MAX) return false;
    if (r.c < 0 || r.c > INT32_MAX) return false;
    last_id_ = r.a;
    sent_[static_cast<std::size_t>(r.a) % kSentCache] = {r.a + 1, seq, t, r.b, static_cast<std::int32_t>(r.c), r.node};
    close_broadcast();
    broadcasts_.rows.push_back({seq, t, r.a, r.c, r.node, MessageLabel::unpack(r.b), blob});
    open_ = true;
    open_next_ = seq + 1;
    return true;
  }
  if (r.kind != "msg.rx" || r.peer < 0) return false;
  const SentMessage& m = sent_[static_cast<std::size_t>(r.a) % kSentCache];
  if (m.id_plus_1 != r.a + 1 || m.src != r.node || m.label != r.b || m.size != r.c || m.t_ns != r.d || t < r.d) return false;
  std::size_t fate = 0;
  while (fate < fates_.size() && fates_[fate] != r.cause) ++fate;
  if (fate == fates_.size()) return false;
  const std::int64_t delay = t - r.d;
  if (fate == 0 ? r.nv != 1 || r.v[0] != Duration::nanoseconds(delay).seconds() || std::signbit(r.v[0]) : r.nv != 0)
    return false;
  if (open_ && delay == 0 && seq == open_next_ && m.seq == broadcasts_.rows.back().seq) {
    // The next decision right after its broadcast: into the broadcast's JSON.
    BroadcastRow& b = broadcasts_.rows.back();
    const std::size_t before = decisions_.size();
    if (b.decisions_size == 0) b.decisions_at = static_cast<std::uint32_t>(before);
    decisions_ += b.decisions_size == 0 ? "[[" : ",[";
    char num[24];
    decisions_.append(num, static_cast<std::size_t>(std::to_chars(num, num + sizeof num, r.peer).ptr - num));
    decisions_ += ',';
    decisions_.append(num, static_cast<std::size_t>(std::to_chars(num, num + sizeof num, fate).ptr - num));
    decisions_ += ']';
    b.decisions_size += static_cast<std::uint32_t>(decisions_.size() - before);
    ++open_next_;
    return true;
  }
  close_broadcast();
  arrivals_.rows.push_back({seq, m.seq, delay, r.peer, static_cast<std::int32_t>(fate)});
  return true;
}

void EventLogWriter::write_row(const TraceRecord& r, std::string_view blob) {
  if (!tx_) tx_ = std::make_unique<Transaction>(db_);
  const auto seq = static_cast<std::int64_t>(seq_++);
  const std::int64_t t = r.t.ns();
  // A plant step or ADMM iteration fits its table if it has no field that table lacks, and
  // no NaN (SQLite would store it as NULL).
  const auto plain = [&r] {
    if (r.peer >= 0 || r.d != 0 || !r.cause.empty() || r.node < 0) return false;
    for (int i = 0; i < r.nv; ++i)
      if (!std::isfinite(r.v[static_cast<std::size_t>(i)])) return false;
    return true;
  };
  if (r.kind.starts_with("msg.") && route_message(seq, r, blob)) {
    // route_message() kept or closed the open broadcast
  } else {
    close_broadcast();  // its decisions are over
    if (r.kind == "plant.step" && r.a == 0 && r.b == 0 && r.c == 0 && r.nv == 5 && plain()) {
      states_.rows.push_back({seq, t, r.node, {r.v[0], r.v[1], r.v[2], r.v[3], r.v[4]}});
    } else if (r.kind == "admm.iter" && r.nv == 4 && plain() && r.v[3] >= 0 && r.v[3] < 1e9 &&
               r.v[3] == static_cast<double>(static_cast<std::int64_t>(r.v[3])) && !std::signbit(r.v[3])) {
      admm_.rows.push_back({seq, t, r.a, r.b, r.c, static_cast<std::int64_t>(r.v[3]), r.node, r.v[0], r.v[1], r.v[2], r.wall});
    } else {
      records_.rows.push_back({seq, r});
      if (r.kind == "topology") {
        Statement& s = *ins_topo_;
        s.bind(1, t).bind_static(2, r.cause);
        if (r.node >= 0) s.bind(3, static_cast<std::int64_t>(r.node)); else s.bind_null(3);
        if (r.peer >= 0) s.bind(4, static_cast<std::int64_t>(r.peer)); else s.bind_null(4);
        s.bind(5, seq).run();
      }
    }
  }
  if (++pending_ >= batch_rows_) commit_batch();
}

template <>
void EventLogWriter::Buffer<EventLogWriter::FieldRow>::column(std::size_t i, int c, Cell& o) const {
  const FieldRow& r = rows[i];
  switch (c) {
    case 0: o.set(static_cast<std::int64_t>(r.ix)); break;
    case 1: o.set(static_cast<std::int64_t>(r.iy)); break;
    case 2: o.set(r.x); break;
    case 3: o.set(r.y); break;
    default: o.set(r.phi);
  }
}

void EventLogWriter::write_field(const FieldGrid& g) {
  if (finished_) return;
  wait_idle();  // the writer thread is idle and waits: this thread may use the connection
  end_of_run();
  db_.exec("PRAGMA wal_autocheckpoint=0");  // one checkpoint at the end: finish()
  Transaction t(db_);
  field_.rows.clear();
  for (int iy = 0; iy < g.ny; ++iy)
    for (int ix = 0; ix < g.nx; ++ix)
      field_.rows.push_back({ix, iy, g.x0 + ix * g.dx, g.y0 + iy * g.dy, g.values[static_cast<std::size_t>(iy * g.nx + ix)]});
  drain(field_);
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
    work_cv_.notify_all();
    thread_.join();
  }
  if (!set_up_) {  // not even the run row exists
    if (failure) std::rethrow_exception(failure);
    return;
  }
  if (!failure) {
    try {
      end_of_run();
    } catch (...) {
      failure = std::current_exception();
    }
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
  db_.exec("PRAGMA wal_autocheckpoint=0");  // one checkpoint, after the indexes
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
  ins_topo_.reset();
  field_.insert.reset();
  records_.insert.reset();
  broadcasts_.insert.reset();
  arrivals_.insert.reset();
  states_.insert.reset();
  admm_.insert.reset();
  db_.exec("PRAGMA wal_checkpoint(TRUNCATE)");
  if (failure) std::rethrow_exception(failure);
}

}  // namespace dmpc::eventlog
