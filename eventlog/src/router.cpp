#include "router.hpp"

#include "codec.hpp"

#include <charconv>
#include <cmath>
#include <new>
#include <optional>

namespace dmpc::eventlog {

namespace {
// K's fields hold r exactly (its kind is K's: checked by the caller's routing).
template <class K>
bool fits_exactly(const TraceRecord& r, const K& k) {
  return trace::same_bits(r, trace::to_record(k, r.t));
}

bool finite_values(const TraceRecord& r) {
  for (int i = 0; i < r.nv; ++i)
    if (!std::isfinite(r.v[static_cast<std::size_t>(i)])) return false;
  return true;
}
}  // namespace

TableRouter::TableRouter(Database& db, std::vector<std::string> fates, std::size_t batch_rows, Level level)
    : sent_(static_cast<SentMessage*>(std::calloc(kSentCache, sizeof(SentMessage)))), fates_(std::move(fates)), level_(level), db_(db),
      batch_rows_(batch_rows) {
  if (!sent_) throw std::bad_alloc();
  broadcasts_.text = &decisions_;
}

void TableRouter::prepare() {
  records_.attach(db_, "records", Chunk::kRecords);
  broadcasts_.attach(db_, "broadcasts", Chunk::kRecords);
  arrivals_.attach(db_, "arrivals", Chunk::kRecords);
  states_.attach(db_, "states", Chunk::kRecords);
  admm_.attach(db_, "admm", Chunk::kRecords);
  field_.attach(db_, "field_grid", Chunk::kRecords);
  count_rows_.attach(db_, "edge_counts", Chunk::kRecords);
  ins_topo_ = std::make_unique<Statement>(db_, "INSERT INTO topology (t_ns, kind, a, b, event_seq) VALUES (?, ?, ?, ?, ?)");
}

void TableRouter::write(const TraceRecord& r, LabelIds ids) {
  if (!tx_) tx_ = std::make_unique<Transaction>(db_);
  const bool full = level_ == Level::full;  // else 'states': messages were counted (message_counts.hpp)
  if (!full && trace::same_text(r.kind, kSkipped)) {
    seq_ += static_cast<std::uint64_t>(r.a);
    return;
  }
  if (!full && trace::same_text(r.kind, kCounted)) {
    count_rows_.rows.push_back(count_row(r));
    if (++pending_ >= batch_rows_) commit_batch();
    return;
  }
  const auto seq = static_cast<std::int64_t>(seq_++);
  bool stored = false;
  switch (table_for(r.kind, ids.kind)) {  // at 'states', a message record here did not fit a count: kept whole
    case trace::LogTable::broadcasts: stored = full && write_broadcast(seq, r); break;    // keeps or closes
    case trace::LogTable::receptions: stored = full && write_reception(seq, r, ids.cause); break;    // the open broadcast
    case trace::LogTable::states: stored = write_state(seq, r); break;
    case trace::LogTable::admm: stored = write_admm(seq, r); break;
    default: break;
  }
  if (!stored) write_record(seq, r);
  if (++pending_ >= batch_rows_) commit_batch();
}

trace::LogTable TableRouter::table_for(std::string_view kind, std::uint8_t label) {
  if (label == LabelIds::kInline) return trace::table_of(kind);
  std::uint8_t& cached = table_by_label_[label];
  if (cached == 0) cached = static_cast<std::uint8_t>(static_cast<int>(trace::table_of(kind)) + 1);
  return static_cast<trace::LogTable>(cached - 1);
}

std::size_t TableRouter::fate_of(std::string_view fate, std::uint8_t label) {
  const auto find = [&] {
    std::size_t f = 0;
    while (f < fates_.size() && fates_[f] != fate) ++f;
    return f;
  };
  if (label == LabelIds::kInline || label == LabelIds::kEmpty || fates_.size() >= 255) return find();
  std::uint8_t& cached = fate_by_label_[label];
  if (cached == 0) cached = static_cast<std::uint8_t>(find() + 1);
  return cached - 1;
}

// A broadcast fits broadcasts if that table holds every one of its fields, so that the
// views rebuild it exactly.
bool TableRouter::write_broadcast(std::int64_t seq, const TraceRecord& r) {
  const auto tx = trace::from<trace::MsgTx>(r);
  if (!fits_exactly(r, tx) || tx.src < 0 || tx.id <= last_id_ || tx.id == INT64_MAX ||
      tx.size_bytes < 0 || tx.size_bytes > INT32_MAX)
    return false;
  const std::int64_t t = r.t.ns();
  last_id_ = tx.id;
  sent_[static_cast<std::size_t>(tx.id) % kSentCache] = {tx.id + 1, seq, t, r.b, static_cast<std::int32_t>(tx.size_bytes), tx.src};
  close_broadcast();
  broadcasts_.rows.push_back({seq, t, tx.id, tx.size_bytes, tx.src, tx.label, tx.payload});
  open_ = true;
  open_next_ = seq + 1;
  return true;
}

// A decision fits if its broadcast is in the cache and it repeats the broadcast's fields,
// its fate is known, and it has a delay exactly when delivered (the one the times give).
bool TableRouter::write_reception(std::int64_t seq, const TraceRecord& r, std::uint8_t fate_label) {
  const auto rx = trace::from<trace::MsgRx>(r);
  if (!fits_exactly(r, rx) || rx.src < 0 || rx.dst < 0 || rx.id < 0) return false;
  const std::int64_t t = r.t.ns(), t_sent = rx.t_sent.ns();
  const SentMessage& m = sent_[static_cast<std::size_t>(rx.id) % kSentCache];
  if (m.id_plus_1 != rx.id + 1 || m.src != rx.src || m.label != rx.label.packed() || m.size != rx.size_bytes ||
      m.t_ns != t_sent || t < t_sent)
    return false;
  const std::uint8_t known = fate_by_label_[fate_label];  // never set for kInline and kEmpty
  const std::size_t fate = known != 0 ? known - 1u : fate_of(rx.fate, fate_label);
  if (fate == fates_.size()) return false;
  const std::int64_t delay = t - t_sent;
  if (fate == 0 ? !rx.delay_s || *rx.delay_s != Duration::nanoseconds(delay).seconds() || std::signbit(*rx.delay_s)
                : rx.delay_s.has_value())
    return false;
  if (open_ && delay == 0 && seq == open_next_ && m.seq == broadcasts_.rows.back().seq) {
    append_decision(rx.dst, fate);  // the next decision right after its broadcast
    return true;
  }
  close_broadcast();
  arrivals_.rows.push_back({seq, m.seq, delay, rx.dst, static_cast<std::int32_t>(fate)});
  return true;
}

// Into the open broadcast's JSON: [[dst, fate], ...] (one append per decision).
void TableRouter::append_decision(std::int32_t dst, std::size_t fate) {
  BroadcastRow& b = broadcasts_.rows.back();
  if (b.decisions_size == 0) b.decisions_at = static_cast<std::uint32_t>(decisions_.size());
  char text[2 + 11 + 1 + 20 + 1];  // ",[" dst "," fate "]"
  char* p = text;
  *p++ = b.decisions_size == 0 ? '[' : ',';
  *p++ = '[';
  p = dst >= 0 && dst < 10 ? (*p = static_cast<char>('0' + dst), p + 1) : std::to_chars(p, p + 11, dst).ptr;
  *p++ = ',';
  p = fate < 10 ? (*p = static_cast<char>('0' + fate), p + 1) : std::to_chars(p, p + 20, fate).ptr;
  *p++ = ']';
  decisions_.append(text, static_cast<std::size_t>(p - text));
  b.decisions_size += static_cast<std::uint32_t>(p - text);
  ++open_next_;
}

void TableRouter::close_broadcast() {
  if (!open_) return;
  open_ = false;
  BroadcastRow& b = broadcasts_.rows.back();
  if (b.decisions_size == 0) return;
  decisions_ += ']';
  ++b.decisions_size;
}

// A plant step or ADMM iteration fits its table if it has no field that table lacks, and
// no NaN (SQLite would store it as NULL).
bool TableRouter::write_state(std::int64_t seq, const TraceRecord& r) {
  const auto s = trace::from<trace::PlantStep>(r);
  if (!fits_exactly(r, s) || s.robot < 0 || !finite_values(r)) return false;
  close_broadcast();
  states_.rows.push_back({seq, r.t.ns(), s});
  return true;
}

bool TableRouter::write_admm(std::int64_t seq, const TraceRecord& r) {
  const auto a = trace::from<trace::AdmmIter>(r);
  if (!fits_exactly(r, a) || a.robot < 0 || !finite_values(r) || a.status < 0 || a.status >= 1000000000)
    return false;
  close_broadcast();
  admm_.rows.push_back({seq, r.t.ns(), a});
  return true;
}

void TableRouter::write_record(std::int64_t seq, const TraceRecord& r) {
  close_broadcast();  // its decisions are over
  records_.rows.push_back({seq, r});
  if (r.kind != trace::Topology::kName) return;
  const auto topo = trace::from<trace::Topology>(r);
  Statement& s = *ins_topo_;
  s.bind(1, r.t.ns()).bind_static(2, topo.change);
  if (topo.a >= 0) s.bind(3, static_cast<std::int64_t>(topo.a)); else s.bind_null(3);
  if (topo.b >= 0) s.bind(4, static_cast<std::int64_t>(topo.b)); else s.bind_null(4);
  s.bind(5, seq).run();
}

// Writes every buffered row but an open broadcast's, which is carried over (see above).
void TableRouter::drain_all() {
  std::optional<BroadcastRow> carry;
  if (open_) {
    carry = broadcasts_.rows.back();
    broadcasts_.rows.pop_back();
    open_decisions_.assign(decisions_, carry->decisions_at, carry->decisions_size);
  }
  records_.drain();
  broadcasts_.drain();  // may read open_payload_ (a row carried before): only now may it change
  decisions_.clear();
  arrivals_.drain();
  states_.drain();
  admm_.drain();
  count_rows_.drain();
  if (carry) {
    if (carry->payload.data() != open_payload_.data()) open_payload_.assign(carry->payload);  // out of the chunk
    carry->payload = open_payload_;
    carry->decisions_at = 0;
    decisions_ = open_decisions_;
    broadcasts_.rows.push_back(*carry);
  }
}

void TableRouter::end_chunk(bool commit_asked) {
  drain_all();  // the buffered rows point into the chunk
  // A commit asked for is granted at most every kMinCommitInterval of wall time (each
  // rewrites the partly filled last page of every table). When commits happen changes
  // only which prefix of the log a crash leaves, never the log.
  if (commit_asked && std::chrono::steady_clock::now() - last_commit_ >= kMinCommitInterval) commit_batch();
}

void TableRouter::abandon() {
  records_.rows.clear();
  broadcasts_.rows.clear();
  decisions_.clear();
  open_ = false;
  arrivals_.rows.clear();
  states_.rows.clear();
  admm_.rows.clear();
  count_rows_.rows.clear();
  tx_.reset();  // rolls back the partial batch
}

void TableRouter::commit_batch() {
  drain_all();
  if (tx_) {
    tx_->commit();
    tx_.reset();
  }
  pending_ = 0;
  last_commit_ = std::chrono::steady_clock::now();
}

void TableRouter::end_of_run() {
  close_broadcast();
  commit_batch();
}

void TableRouter::write_field(const EventLogWriter::FieldGrid& g) {
  if (level_ == Level::summary) return;
  Transaction t(db_);
  field_.rows.clear();
  for (int iy = 0; iy < g.ny; ++iy)
    for (int ix = 0; ix < g.nx; ++ix)
      field_.rows.push_back({ix, iy, g.x0 + ix * g.dx, g.y0 + iy * g.dy, g.values[static_cast<std::size_t>(iy * g.nx + ix)]});
  field_.drain();
  t.commit();
}

void TableRouter::release() {
  tx_.reset();
  ins_topo_.reset();
  for (std::unique_ptr<Statement>* s : {&field_.insert, &records_.insert, &broadcasts_.insert, &arrivals_.insert,
                                        &states_.insert, &admm_.insert, &count_rows_.insert})
    s->reset();
}

}  // namespace dmpc::eventlog
