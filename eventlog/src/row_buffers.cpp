#include "row_buffers.hpp"

#include <variant>

namespace dmpc::eventlog {

namespace {
void set(Cell& o, std::int32_t v) { o.set(static_cast<std::int64_t>(v)); }
void set(Cell& o, std::int64_t v) { o.set(v); }
void set(Cell& o, double v) { o.set(v); }
void set(Cell& o, const std::optional<double>& v) {
  if (v) o.set(*v); else o.set_null();
}
template <class V>
void set(Cell& o, const V&) {  // never called: see numeric()
  o.set_null();
}
// Every field of the kind is a number (the first four alternatives of trace::Member).
template <class Kind>
constexpr bool numeric() {
  for (const auto& f : Kind::kFields)
    if (f.member.index() > 3) return false;
  return true;
}

// A kind's typed row: the sequence number, the time, then the kind's declared fields.
template <class Kind>
void kind_column(const KindRow<Kind>& r, int c, Cell& o) {
  static_assert(numeric<Kind>(), "a typed table's columns are numbers");
  if (c == 0) return o.set(r.seq);
  if (c == 1) return o.set(r.t_ns);
  std::visit([&](auto m) { set(o, r.k.*m); }, Kind::kFields[static_cast<std::size_t>(c - 2)].member);
}
template <class Kind>
std::string kind_columns() {
  std::string s = "event_seq, t_ns";
  for (const auto& f : Kind::kFields) (s += ", ") += f.column;
  return s;
}
}  // namespace

template <>
std::string columns_of<RecordRow>() { return "seq, t_ns, kind, robot, peer, a, b, c, d, detail, v0, v1, v2, v3, v4, v5"; }
template <>
std::string columns_of<BroadcastRow>() { return "event_seq, id, t_ns, kind, src, cycle, iteration, size_bytes, payload, decisions"; }
template <>
std::string columns_of<ArrivalRow>() { return "event_seq, tx_seq, dst, fate, delay_ns"; }
template <>
std::string columns_of<StateRow>() { return kind_columns<trace::PlantStep>(); }
template <>
std::string columns_of<AdmmRow>() { return kind_columns<trace::AdmmIter>(); }
template <>
std::string columns_of<CountRow>() {
  return "cycle, src, dst, fate, beacons, beacon_bytes, updates, update_bytes, consensus, consensus_bytes";
}
template <>
std::string columns_of<FieldRow>() { return "ix, iy, x_m, y_m, phi"; }

template <class Row>
void RowBuffer<Row>::attach(Database& db, const std::string& table, std::size_t reserve) {
  const std::string source = "dmpc_rows_" + table, columns = columns_of<Row>();
  db.attach_rows(source, columns, this);
  // OR ROLLBACK: a failing row ends the whole transaction (as any error does here), so
  // SQLite keeps no statement journal to undo the statement alone (docs/PERFORMANCE.md).
  insert = std::make_unique<Statement>(db, "INSERT OR ROLLBACK INTO " + table + " (" + columns + ") SELECT * FROM " + source);
  rows.reserve(reserve);
}

template <>
void RowBuffer<RecordRow>::column(std::size_t i, int c, Cell& o) const {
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
void RowBuffer<BroadcastRow>::column(std::size_t i, int c, Cell& o) const {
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
      else o.set_static_text(std::string_view(*text).substr(r.decisions_at, r.decisions_size));
  }
}

template <>
void RowBuffer<ArrivalRow>::column(std::size_t i, int c, Cell& o) const {
  const ArrivalRow& r = rows[i];
  switch (c) {
    case 0: o.set(r.seq); break;
    case 1: o.set(r.tx_seq); break;
    case 2: o.set(static_cast<std::int64_t>(r.dst)); break;
    case 3: o.set(static_cast<std::int64_t>(r.fate)); break;
    default: o.set(r.delay_ns);
  }
}

template <>
void RowBuffer<StateRow>::column(std::size_t i, int c, Cell& o) const { kind_column(rows[i], c, o); }
template <>
void RowBuffer<AdmmRow>::column(std::size_t i, int c, Cell& o) const { kind_column(rows[i], c, o); }

template <>
void RowBuffer<FieldRow>::column(std::size_t i, int c, Cell& o) const {
  const FieldRow& r = rows[i];
  switch (c) {
    case 0: o.set(static_cast<std::int64_t>(r.ix)); break;
    case 1: o.set(static_cast<std::int64_t>(r.iy)); break;
    case 2: o.set(r.x); break;
    case 3: o.set(r.y); break;
    default: o.set(r.phi);
  }
}

template <>
void RowBuffer<CountRow>::column(std::size_t i, int c, Cell& o) const {
  const CountRow& r = rows[i];
  switch (c) {
    case 0: o.set(r.cycle); break;
    case 1: o.set(static_cast<std::int64_t>(r.src)); break;
    case 2: if (r.dst >= 0) o.set(static_cast<std::int64_t>(r.dst)); else o.set_null(); break;
    case 3: if (r.fate >= 0) o.set(static_cast<std::int64_t>(r.fate)); else o.set_null(); break;
    default: {
      const auto k = static_cast<std::size_t>((c - 4) / 2);
      o.set((c - 4) % 2 == 0 ? r.messages[k] : r.bytes[k]);
    }
  }
}

template struct RowBuffer<RecordRow>;
template struct RowBuffer<BroadcastRow>;
template struct RowBuffer<ArrivalRow>;
template struct RowBuffer<StateRow>;
template struct RowBuffer<AdmmRow>;
template struct RowBuffer<FieldRow>;
template struct RowBuffer<CountRow>;

}  // namespace dmpc::eventlog
