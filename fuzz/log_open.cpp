// Fuzz target: the one open path of every command that reads a log
// (study/replay/src/log_file.cpp) and one read of each table and view of the schema
// (read_whole_log), on mutations of a small valid log. The base log is made once per
// process (two robots, two cycles, a link fault; 1 KiB pages, rollback journal). The
// input is a list of mutations, each a tag byte and its operands (little-endian):
//
//   0 page:   u16 page, u16 offset, u8 n, n bytes  written into that page of the file
//   1 value:  u8 table, u16 row, u8 column, u8 type, value  one cell set by SQL (type 0
//             NULL, 1 integer: u64, 2 real: u64 bits, 3 text: u8 n + n bytes, 4 blob: the same)
//   2 delete: u8 table, u16 row  one row deleted
//   3 schema: u8 object, u8 n, n bytes  the CREATE statement of a table, view or index in
//             sqlite_master replaced (writable_schema), as a hostile editor would
//   4 cut:    u16 page  the file truncated there
//
// Row and schema mutations are applied first, through SQLite (CHECK constraints off), then
// page and cut mutations to the file's bytes, each in input order. Contract: read_whole_log
// returns, or throws std::invalid_argument or ScenarioError naming the file (exit status
// 2); an SqliteError (exit 1), a ReadInterrupted or any other exception is a finding, as
// are the sanitizers' reports and libFuzzer's timeout (the guard must bound every query);
// the unmutated log reads. Unlike eventlog_replay nothing is re-executed, so an execution
// costs the reader alone.
#include <sqlite3.h>
#include <stdlib.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

#include <google/protobuf/stubs/logging.h>

#include "dmpc/replay/replay.hpp"
#include "dmpc/run/runner.hpp"
#include "dmpc/run/summary.hpp"
#include "dmpc/eventlog/sqlite.hpp"
#include "fuzz_support.hpp"
#include "tiny_log.hpp"

namespace {

using namespace dmpc;
namespace fs = std::filesystem;

constexpr const char* kTiny = R"(
name: "open-fuzz"
seed: 5
duration_s: 0.2
curve { name: "quartic" params { key: "a" value: 0.0625 } params { key: "b" value: -0.4 } params { key: "c" value: 1 } }
robots { count: 2 line_from { x: 4.0 y: -0.35 } line_step { x: 0 y: 0.7 } radius_m: 0.3 }
controller { eta1: 1 eta2: 5 eta3: 5 zeta: 10 eps: 0.36 theta_d1: 0.5 theta_d2: 0.5 theta_max: 1 rho: 4
             horizon_s: 0.3 prediction_step_s: 0.1 }
admm { n_max: 2 }
timing { dt_s: 0.1 }
network { range_m: 1.0 }
faults { t_s: 0.1 kind: "link_down" a: 0 b: 1 }
)";

// The tables a value or delete mutation picks from (every table of the schema).
constexpr const char* kTables[] = {"run",     "robots",     "field_grid", "message_kinds", "fates",   "records",
                                   "broadcasts", "arrivals", "states",     "admm",          "edge_counts", "topology"};
constexpr std::size_t kPage = 1024;

using fuzz::slurp;

struct Base {
  fs::path dir;
  std::string log;
};

const Base& base() {
  static const Base b = [] {
    google::protobuf::SetLogHandler(nullptr);
    Base x;
    x.dir = fs::temp_directory_path() / ("dmpc-fuzz-open-" + std::to_string(::getpid()));
    fs::create_directories(x.dir);
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(fs::temp_directory_path() / ("dmpc-fuzz-open-" + std::to_string(::getpid())), ec);
    });
    x.log = fuzz::write_tiny_log(kTiny, "open-fuzz", x.dir / "base.sqlite");
    return x;
  }();
  return b;
}

std::string quoted(std::string_view bytes, bool blob) {
  static const char* hex = "0123456789abcdef";
  std::string o = "x'";
  for (unsigned char c : bytes) o += hex[c >> 4], o += hex[c & 15];
  o += "'";
  return blob ? o : "CAST(" + o + " AS TEXT)";
}

// One value or delete mutation: a row picked by its rank in rowid order, a column by its
// position in the table (its name is looked up when applied, so any table works).
struct RowEdit {
  std::string table;
  unsigned row = 0, column = 0;
  std::string value;  // SQL literal; empty: delete the row
};

RowEdit row_edit(fuzz::Reader& in, bool del) {
  RowEdit e;
  e.table = kTables[in.u8() % std::size(kTables)];
  e.row = in.u16() % 512;
  if (del) return e;
  e.column = in.u8() % 20;
  switch (in.u8() % 5) {
    case 0: e.value = "NULL"; break;
    case 1: e.value = std::to_string(static_cast<std::int64_t>(in.u32() | static_cast<std::uint64_t>(in.u32()) << 32)); break;
    case 2: {
      const std::uint64_t bits = in.u32() | static_cast<std::uint64_t>(in.u32()) << 32;
      double d;
      std::memcpy(&d, &bits, sizeof d);
      char buf[40];
      std::snprintf(buf, sizeof buf, "%.17g", d);
      e.value = std::isfinite(d) ? buf : "1e999";
      break;
    }
    default: {
      const bool blob = in.u8() & 1;
      e.value = quoted(in.bytes(in.u8()), blob);
    }
  }
  return e;
}

void apply_sql(const std::string& path, const std::vector<RowEdit>& edits, const std::vector<std::pair<int, std::string>>& schema) {
  if (edits.empty() && schema.empty()) return;
  sqlite3* db = nullptr;
  if (sqlite3_open(path.c_str(), &db) != SQLITE_OK) {
    sqlite3_close(db);
    return;
  }
  sqlite3_exec(db, "PRAGMA ignore_check_constraints = ON", nullptr, nullptr, nullptr);
  for (const auto& e : edits) {
    const std::string row =
        "(SELECT rowid FROM " + e.table + " ORDER BY rowid LIMIT 1 OFFSET " + std::to_string(e.row) + ")";
    if (e.value.empty()) {
      sqlite3_exec(db, ("DELETE FROM " + e.table + " WHERE rowid = " + row).c_str(), nullptr, nullptr, nullptr);
      continue;
    }
    std::string column;
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db, ("SELECT name FROM pragma_table_info('" + e.table + "') LIMIT 1 OFFSET " + std::to_string(e.column)).c_str(),
                           -1, &st, nullptr) == SQLITE_OK && sqlite3_step(st) == SQLITE_ROW && sqlite3_column_text(st, 0))
      column = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
    sqlite3_finalize(st);
    if (column.empty()) continue;
    sqlite3_exec(db, ("UPDATE " + e.table + " SET \"" + column + "\" = " + e.value + " WHERE rowid = " + row).c_str(), nullptr, nullptr,
                 nullptr);
  }
  if (!schema.empty()) {
    sqlite3_exec(db, "PRAGMA writable_schema = ON", nullptr, nullptr, nullptr);
    for (const auto& [object, sql] : schema) {
      sqlite3_stmt* st = nullptr;
      if (sqlite3_prepare_v2(db, "UPDATE sqlite_master SET sql = ? WHERE rowid = (SELECT rowid FROM sqlite_master ORDER BY rowid "
                                 "LIMIT 1 OFFSET ?)", -1, &st, nullptr) == SQLITE_OK) {
        sqlite3_bind_text(st, 1, sql.data(), static_cast<int>(sql.size()), SQLITE_TRANSIENT);
        sqlite3_bind_int(st, 2, object % 40);
        sqlite3_step(st);
      }
      sqlite3_finalize(st);
    }
    sqlite3_exec(db, "PRAGMA writable_schema = OFF", nullptr, nullptr, nullptr);
  }
  sqlite3_close(db);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const Base& b = base();
  const std::string path = (b.dir / "log.sqlite").string();
  std::error_code ec;
  for (const char* s : {"-wal", "-shm", "-journal"}) fs::remove(path + s, ec);
  {
    std::ofstream o(path, std::ios::binary | std::ios::trunc);
    o << b.log;
  }
  // Parse the input: SQL mutations are collected, byte mutations kept in order.
  struct Patch {
    std::size_t at;
    std::string bytes;
    bool cut;
  };
  std::vector<RowEdit> updates;
  std::vector<std::pair<int, std::string>> schema;
  std::vector<Patch> patches;
  fuzz::Reader in(data, size);
  while (!in.empty()) {
    switch (in.u8() % 5) {
      case 0: {
        const std::size_t page = in.u16(), offset = in.u16() % kPage;
        patches.push_back({page * kPage + offset, std::string(in.bytes(in.u8())), false});
        break;
      }
      case 1: updates.push_back(row_edit(in, false)); break;
      case 2: updates.push_back(row_edit(in, true)); break;
      case 3: {
        const int object = in.u8();
        schema.emplace_back(object, std::string(in.bytes(in.u8())));
        break;
      }
      default: patches.push_back({static_cast<std::size_t>(in.u16()) * kPage, "", true});
    }
  }
  apply_sql(path, updates, schema);
  if (!patches.empty()) {
    std::string bytes = slurp(path);
    for (const auto& p : patches) {
      const std::size_t at = bytes.empty() ? 0 : p.at % (bytes.size() + 1);
      if (p.cut) bytes.resize(at);
      else if (!p.bytes.empty()) {
        if (bytes.size() < at + p.bytes.size()) bytes.resize(at + p.bytes.size());
        bytes.replace(at, p.bytes.size(), p.bytes);
      }
    }
    std::ofstream o(path, std::ios::binary | std::ios::trunc);
    o << bytes;
  }
  const bool say = std::getenv("DMPC_FUZZ_SAY") != nullptr;  // what each input gave, for making seeds
  try {
    const std::uint64_t rows = study::read_whole_log(path);
    if (say) std::fprintf(stderr, "read %llu rows\n", static_cast<unsigned long long>(rows));
    if (size == 0 && rows == 0) fuzz::finding("log_open", "the unmutated log reads no rows");
  } catch (const eventlog::SqliteError& e) {
    fuzz::finding("log_open", std::string("an SQLite error of exit status 1 (not bad input): ") + e.what());
  } catch (const eventlog::ReadInterrupted& e) {
    fuzz::finding("log_open", std::string("interrupted without a signal: ") + e.what());
  } catch (const std::exception& e) {
    if (say) std::fprintf(stderr, "refused: %s\n", e.what());
    const bool bad_input = dynamic_cast<const std::invalid_argument*>(&e) || dynamic_cast<const study::ScenarioError*>(&e);
    if (size == 0) fuzz::finding("log_open", std::string("the unmutated log: ") + e.what());
    if (!bad_input) fuzz::finding("log_open", std::string("an exception that is not bad input: ") + e.what());
    if (std::string(e.what()).find(path) == std::string::npos)
      fuzz::finding("log_open", std::string("an error that does not name the log: ") + e.what());
  }
  return 0;
}
