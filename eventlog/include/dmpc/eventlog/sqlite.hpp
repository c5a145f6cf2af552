#pragma once
// Thin RAII over the SQLite C API (after SQLiteCpp): a Database owns its connection, a
// Statement is finalized by its destructor, a Transaction rolls back in its destructor
// unless committed and never throws there. Every error names the database file.
#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <unordered_map>
#include <string>
#include <string_view>

struct sqlite3;
struct sqlite3_stmt;
struct sqlite3_context;

namespace dmpc::eventlog {

class SqliteError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// An error reading a database opened as untrusted input (Database::guard_untrusted): the
// file cannot be read as what it claims to be, which is bad input (exit status 2), not a
// failure of dmpcsim's (SqliteError, 1).
class UnreadableDatabase : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// A query on an untrusted database ended by its stop predicate (SIGINT or SIGTERM): the
// command exits 130.
class ReadInterrupted : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// One value of a RowSource's row, as SQLite reads it. Text and blobs are not copied: they
// must stay valid until the statement reading them is done.
class Cell {
 public:
  explicit Cell(sqlite3_context* ctx) : ctx_(ctx) {}
  void set(std::int64_t v);
  void set(double v);
  void set_null();
  void set_static_text(std::string_view t);
  void set_static_blob(std::string_view b);

 private:
  sqlite3_context* ctx_;
};

// Rows in memory that a connection reads as a table (see Database::attach_rows).
class RowSource {
 public:
  virtual ~RowSource() = default;
  virtual std::size_t size() const = 0;
  virtual void column(std::size_t row, int col, Cell& out) const = 0;
};

class Database {
 public:
  enum class Mode { create, read_write, read_only };
  // create: a new file. An existing one is replaced unless another connection holds it
  // locked: it is renamed to "<path>.replaced", which remove_replaced() deletes.
  // Throws SqliteError naming the file.
  Database(std::string path, Mode mode);
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;
  ~Database();

  void exec(std::string_view sql);  // one or more statements
  void remove_replaced() const;
  // Makes `source` readable on this connection as the table `name` (an eponymous virtual
  // table with the given column list, e.g. "a, b, c"), so that one
  // `INSERT INTO t SELECT * FROM name` copies all its rows: no parameters are bound and one
  // statement runs per batch instead of one per row. `source` must outlive the connection.
  void attach_rows(const std::string& name, const std::string& columns, const RowSource* source);
  // Hardens a read-only connection to a file someone else may have written, before its
  // first query (docs/RELIABILITY.md, "Reading logs you did not write"): defensive mode,
  // no functions or virtual tables run from the file's schema (trusted_schema off),
  // SQLite's limits lowered to what a dmpcsim log needs, and a progress handler that
  // polls `stop` (a signal) and a work budget, so that no query runs unbounded whatever
  // the file holds. From then on every SQLite error on this connection is an
  // UnreadableDatabase (a stop: ReadInterrupted).
  void guard_untrusted(std::function<bool()> stop);
  sqlite3* handle() const { return db_; }
  const std::string& path() const { return path_; }
  [[noreturn]] void fail(const std::string& what) const;

 private:
  struct Guard {
    std::function<bool()> stop;
    std::uint64_t ticks = 0;  // progress-handler calls so far
    bool stopped = false, exhausted = false;
  };
  static int on_progress(void* guard);
  std::string path_;
  sqlite3* db_ = nullptr;
  std::unique_ptr<Guard> guard_;  // set by guard_untrusted
};

class Statement {
 public:
  Statement(Database& db, std::string_view sql);
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  ~Statement();

  Statement& bind(int i, std::int64_t v);
  Statement& bind(int i, double v);
  Statement& bind(int i, std::string_view text);
  Statement& bind_blob(int i, std::string_view bytes);
  // Binds text that outlives the statement's use of it (a literal): no copy.
  Statement& bind_static(int i, std::string_view text);
  Statement& bind_null(int i);
  // Runs a statement that returns no rows, then resets it for reuse.
  void run();
  // Steps a query: true while a row is available.
  bool step();
  void reset();
  int columns() const;
  // Columns by name (SQLiteCpp's getColumn("name")): the index of the result column
  // `name`, mapped once per prepared statement; a name the statement does not return is
  // an SqliteError naming it and the statement. Read a row by name, so that a column
  // added to a SELECT cannot shift the others; the positional forms are for code that
  // walks every column (compare, describe, export).
  int index(std::string_view name) const;
  bool is_null(std::string_view name) const { return is_null(index(name)); }
  std::int64_t get_int(std::string_view name) const { return get_int(index(name)); }
  double get_double(std::string_view name) const { return get_double(index(name)); }
  std::string get_text(std::string_view name) const { return get_text(index(name)); }
  bool is_null(int i) const;
  std::int64_t get_int(int i) const;
  double get_double(int i) const;
  std::string get_text(int i) const;
  std::string column_name(int i) const;
  // Column i of this row holds the same value, of the same storage class, as column j of
  // `other`'s row (reals compared exactly, blobs and text byte for byte).
  bool same_column(int i, const Statement& other, int j) const;
  // The column as text for messages (NULL, integers, reals with 17 digits, blobs as hex).
  std::string describe(int i) const;

 private:
  Database& db_;
  sqlite3_stmt* st_ = nullptr;
  mutable std::unordered_map<std::string, int> names_;  // result column -> index, filled on first use
};

class Transaction {
 public:
  explicit Transaction(Database& db);  // BEGIN IMMEDIATE
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  ~Transaction();  // ROLLBACK unless committed; never throws
  void commit();

 private:
  Database& db_;
  bool done_ = false;
};

}  // namespace dmpc::eventlog
