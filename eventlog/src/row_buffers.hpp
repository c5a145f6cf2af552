#pragma once
// Rows waiting to be inserted, one buffer per table, each readable by SQLite as a table
// (Database::attach_rows), so that one reused INSERT ... SELECT per table and chunk moves
// them all: no parameter is bound, one statement runs per table and chunk. Text and blobs
// are not copied: they point into the chunk being written (or the buffer's text), and the
// buffer is drained before those are released.
//
// The typed tables states and admm take their columns from the field tables of their
// kinds (core/trace_kinds.hpp): a row holds the kind's struct, and its column list and
// values follow the struct's declared fields.
#include <array>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "dmpc/core/trace_kinds.hpp"
#include "dmpc/eventlog/sqlite.hpp"

namespace dmpc::eventlog {

struct RecordRow {  // records: any record, every slot in its own column
  std::int64_t seq;
  TraceRecord r;
};
struct BroadcastRow {
  std::int64_t seq, t_ns, id, size;
  std::int32_t src;
  MessageLabel label;
  std::string_view payload;
  std::uint32_t decisions_at = 0, decisions_size = 0;  // its JSON in the buffer's text (empty: NULL)
};
struct ArrivalRow {
  std::int64_t seq, tx_seq, delay_ns;
  std::int32_t dst, fate;
};
template <class Kind>
struct KindRow {  // states (trace::PlantStep), admm (trace::AdmmIter)
  std::int64_t seq, t_ns;
  Kind k;
};
using StateRow = KindRow<trace::PlantStep>;
using AdmmRow = KindRow<trace::AdmmIter>;
// edge_counts (log level 'states': message_counts.hpp): one row per MPC cycle, sender,
// receiver and fate, with the records and their bytes per message kind.
inline constexpr std::int32_t kCountedKinds = 3;  // wire.Envelope.Kind BEACON, UPDATE, CONSENSUS = 1, 2, 3
struct CountRow {
  std::int64_t cycle;
  std::int32_t src, dst, fate;  // -1: NULL (dst of a broadcast or out_of_range; fate of a broadcast)
  std::array<std::int64_t, kCountedKinds> messages{}, bytes{};  // [kind - 1]
};
struct FieldRow {
  int ix, iy;
  double x, y, phi;
};

template <class Row>
struct RowBuffer final : RowSource {
  std::vector<Row> rows;
  std::unique_ptr<Statement> insert;
  const std::string* text = nullptr;  // text the rows refer to by offset (broadcasts: decisions)
  std::size_t size() const override { return rows.size(); }
  void column(std::size_t row, int col, Cell& out) const override;
  // Makes the buffer readable as dmpc_rows_<table> and prepares its INSERT.
  void attach(Database& db, const std::string& table, std::size_t reserve);
  // Inserts every row (one statement), then empties the buffer. Row order does not
  // matter: every table's primary key is the record's sequence number.
  void drain() {
    if (rows.empty()) return;
    insert->run();
    rows.clear();
  }
};

// The column list of a buffer's table, in the order column() serves them.
template <class Row>
std::string columns_of();

}  // namespace dmpc::eventlog
