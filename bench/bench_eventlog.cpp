// The event-log writer on its own, fed a recorded record stream (the paper scenario's first
// 20 simulated seconds: every record with its payload), so that its cost is measured apart
// from the simulation it normally runs beside (bench/logging_overhead.sh measures that).
//
// BM_EventLogWriter/mode:0 (inline): record() writes on the calling thread: the writer's
//   whole cost per record, SQLite included. items_per_second = records per second.
// BM_EventLogWriter/mode:1 (background): the same stream through the writer thread; the
//   time until finish() returns, as a run sees it when records come faster than the
//   simulation would produce them.
// BM_RecordOnly: record() with the writer thread attached, for the cost the simulation
//   thread pays per record (encoding and handing over): the stream's first 40 000
//   records, few enough that the writer's queue never fills (the recording side never
//   waits). Timed per pass of record() calls only; finish() is outside the timing.
// BM_BareSqliteInserts/end:0: the yardstick of issue 29 for the full log. The rows that
//   BM_EventLogWriter/mode:0 writes (read back from one log it wrote, every table, before
//   the timing) inserted by a bare loop of prepared statements (sqlite3_bind_*,
//   sqlite3_step, sqlite3_reset), one statement per table, in one transaction, into a
//   fresh file made with the writer's own DDL (eventlog::schema_tables()) and PRAGMAs.
//   end:1 adds what the writer does after its last row: the indexes
//   (eventlog::schema_indexes()), the WAL checkpoint and journal_mode=DELETE.
//   counters: rows (every table's rows), and per row CPU time is cpu_time / rows;
//   BM_EventLogWriter/mode:0 reports the same `rows` counter, so the two compare row for
//   row (docs/PERFORMANCE.md, "The writer against a bare SQLite loop").
#include <benchmark/benchmark.h>
#include <sqlite3.h>
#include <unistd.h>

#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

#include "dmpc/replay/replay.hpp"
#include "dmpc/run/runner.hpp"
#include "dmpc/scenario/scenario.hpp"
#include "dmpc/eventlog/writer.hpp"

using namespace dmpc;

namespace {

// Every record of a run, with its own copy of the bytes it points to.
class Recorded final : public TraceSink {
 public:
  std::vector<TraceRecord> records;

 private:
  void do_record(const TraceRecord& r) override {
    records.push_back(r);
    if (!r.blob.empty()) {
      blobs_.push_back(std::make_unique<std::string>(r.blob));
      records.back().blob = *blobs_.back();
    }
  }
  std::vector<std::unique_ptr<std::string>> blobs_;
};

struct Stream {
  study::RunConfig rc;
  Recorded rec;
};
const Stream& stream() {
  static const Stream s = [] {
    Stream st{study::load_scenario(std::string(DMPC_SOURCE_DIR) + "/scenarios/paper.textproto", {{"duration_s", "20"}}), {}};
    study::RunOptions o;
    o.extra_sink = &st.rec;
    study::run_scenario(st.rc, o);
    return st;
  }();
  return s;
}

std::string temp_db(const char* tag = "log") {
  return (std::filesystem::temp_directory_path() /
          ("dmpc-bench-" + std::string(tag) + "-" + std::to_string(::getpid()) + ".sqlite"))
      .string();
}

// ---- the bare loop's rows: every table of a log the writer wrote -------------------------

void check(int rc, sqlite3* db, const char* what) {
  if (rc != SQLITE_OK && rc != SQLITE_DONE && rc != SQLITE_ROW)
    throw std::runtime_error(std::string(what) + ": " + sqlite3_errmsg(db));
}

using Value = std::variant<std::monostate, std::int64_t, double, std::string, std::vector<unsigned char>>;
struct Table {
  std::string insert;                   // INSERT INTO t (c1, ...) VALUES (?, ...)
  std::size_t columns = 0;
  std::vector<Value> cells;             // row-major
};
struct Rows {
  std::vector<Table> tables;
  std::size_t rows = 0;
};

const Rows& writer_rows() {
  static const Rows rows = [] {
    const Stream& s = stream();
    const std::string path = temp_db("rows");
    {
      eventlog::EventLogWriter w(path, study::run_info(s.rc), 50000, eventlog::EventLogWriter::Mode::inline_);
      for (const TraceRecord& r : s.rec.records) w.record(r);
      w.finish("finished");
    }
    Rows out;
    sqlite3* db = nullptr;
    check(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), db, "open");
    sqlite3_stmt* names = nullptr;
    check(sqlite3_prepare_v2(db, "SELECT name FROM sqlite_schema WHERE type = 'table' AND name NOT LIKE 'sqlite_%' ORDER BY rowid", -1,
                             &names, nullptr),
          db, "tables");
    while (sqlite3_step(names) == SQLITE_ROW) {
      const std::string name = reinterpret_cast<const char*>(sqlite3_column_text(names, 0));
      sqlite3_stmt* sel = nullptr;
      check(sqlite3_prepare_v2(db, ("SELECT * FROM \"" + name + "\"").c_str(), -1, &sel, nullptr), db, "select");
      Table t;
      t.columns = static_cast<std::size_t>(sqlite3_column_count(sel));
      std::string cols, marks;
      for (int c = 0; c < static_cast<int>(t.columns); ++c) {
        cols += (c ? ", \"" : "\"") + std::string(sqlite3_column_name(sel, c)) + "\"";
        marks += c ? ", ?" : "?";
      }
      t.insert = "INSERT INTO \"" + name + "\" (" + cols + ") VALUES (" + marks + ")";
      while (sqlite3_step(sel) == SQLITE_ROW) {
        for (int c = 0; c < static_cast<int>(t.columns); ++c) {
          switch (sqlite3_column_type(sel, c)) {
            case SQLITE_INTEGER: t.cells.emplace_back(static_cast<std::int64_t>(sqlite3_column_int64(sel, c))); break;
            case SQLITE_FLOAT: t.cells.emplace_back(sqlite3_column_double(sel, c)); break;
            case SQLITE_TEXT:
              t.cells.emplace_back(std::string(reinterpret_cast<const char*>(sqlite3_column_text(sel, c)),
                                               static_cast<std::size_t>(sqlite3_column_bytes(sel, c))));
              break;
            case SQLITE_BLOB: {
              const auto* b = static_cast<const unsigned char*>(sqlite3_column_blob(sel, c));
              t.cells.emplace_back(std::vector<unsigned char>(b, b + sqlite3_column_bytes(sel, c)));
              break;
            }
            default: t.cells.emplace_back(std::monostate{});
          }
        }
        ++out.rows;
      }
      sqlite3_finalize(sel);
      out.tables.push_back(std::move(t));
    }
    sqlite3_finalize(names);
    sqlite3_close(db);
    std::filesystem::remove(path);
    return out;
  }();
  return rows;
}

void BM_EventLogWriter(benchmark::State& state) {
  const Stream& s = stream();
  const auto mode = state.range(0) == 0 ? eventlog::EventLogWriter::Mode::inline_ : eventlog::EventLogWriter::Mode::background;
  const std::string path = temp_db();
  for (auto _ : state) {
    eventlog::EventLogWriter w(path, study::run_info(s.rc), 50000, mode);
    for (const TraceRecord& r : s.rec.records) w.record(r);
    w.finish("finished");
  }
  state.counters["records"] = static_cast<double>(s.rec.records.size());
  state.counters["rows"] = static_cast<double>(writer_rows().rows);
  state.counters["bytes_per_record"] =
      static_cast<double>(std::filesystem::file_size(path)) / static_cast<double>(s.rec.records.size());
  std::filesystem::remove(path);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * s.rec.records.size()));
}
BENCHMARK(BM_EventLogWriter)->ArgName("mode")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

constexpr std::size_t kRecordOnly = 40000;

void BM_RecordOnly(benchmark::State& state) {
  const Stream& s = stream();
  if (s.rec.records.size() < kRecordOnly) state.SkipWithError("stream too short");
  const std::string path = temp_db();
  for (auto _ : state) {
    state.PauseTiming();
    auto w = std::make_unique<eventlog::EventLogWriter>(path, study::run_info(s.rc));
    state.ResumeTiming();
    for (std::size_t i = 0; i < kRecordOnly; ++i) w->record(s.rec.records[i]);
    state.PauseTiming();
    w->finish("finished");
    w.reset();
    state.ResumeTiming();
  }
  std::filesystem::remove(path);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kRecordOnly));
}
BENCHMARK(BM_RecordOnly)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_BareSqliteInserts(benchmark::State& state) {
  const Rows& rows = writer_rows();
  const bool end = state.range(0) != 0;
  const std::string path = temp_db("bare");
  const std::string ddl = "PRAGMA page_size=16384; PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL; PRAGMA foreign_keys=OFF; "
                          "PRAGMA secure_delete=OFF; PRAGMA wal_autocheckpoint=0; " +
                          std::string(eventlog::schema_tables());
  const std::string indexes(eventlog::schema_indexes());
  for (auto _ : state) {
    std::filesystem::remove(path);
    sqlite3* db = nullptr;
    check(sqlite3_open(path.c_str(), &db), db, "open");
    check(sqlite3_exec(db, ddl.c_str(), nullptr, nullptr, nullptr), db, "schema");
    check(sqlite3_exec(db, "BEGIN", nullptr, nullptr, nullptr), db, "begin");
    for (const Table& t : rows.tables) {
      sqlite3_stmt* ins = nullptr;
      check(sqlite3_prepare_v2(db, t.insert.c_str(), -1, &ins, nullptr), db, "prepare");
      for (std::size_t i = 0; i < t.cells.size(); i += t.columns) {
        for (std::size_t c = 0; c < t.columns; ++c) {
          const int k = static_cast<int>(c) + 1;
          const Value& v = t.cells[i + c];
          if (const auto* n = std::get_if<std::int64_t>(&v)) sqlite3_bind_int64(ins, k, *n);
          else if (const auto* d = std::get_if<double>(&v)) sqlite3_bind_double(ins, k, *d);
          else if (const auto* s = std::get_if<std::string>(&v)) sqlite3_bind_text(ins, k, s->data(), static_cast<int>(s->size()), SQLITE_STATIC);
          else if (const auto* b = std::get_if<std::vector<unsigned char>>(&v)) sqlite3_bind_blob(ins, k, b->data(), static_cast<int>(b->size()), SQLITE_STATIC);
          else sqlite3_bind_null(ins, k);
        }
        check(sqlite3_step(ins), db, "insert");
        sqlite3_reset(ins);
      }
      sqlite3_finalize(ins);
    }
    check(sqlite3_exec(db, "COMMIT", nullptr, nullptr, nullptr), db, "commit");
    if (end) {
      check(sqlite3_exec(db, indexes.c_str(), nullptr, nullptr, nullptr), db, "indexes");
      check(sqlite3_exec(db, "PRAGMA wal_checkpoint(TRUNCATE); PRAGMA journal_mode=DELETE", nullptr, nullptr, nullptr), db, "checkpoint");
    }
    sqlite3_close(db);
  }
  state.counters["rows"] = static_cast<double>(rows.rows);
  std::filesystem::remove(path);
  std::filesystem::remove(path + "-wal");
  std::filesystem::remove(path + "-shm");
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * rows.rows));
}
BENCHMARK(BM_BareSqliteInserts)->ArgName("end")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
