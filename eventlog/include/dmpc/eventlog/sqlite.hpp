#pragma once
// Thin RAII over the SQLite C API (after SQLiteCpp): a Database owns its connection, a
// Statement is finalized by its destructor, a Transaction rolls back in its destructor
// unless committed and never throws there. Every error names the database file.
#include <cstdint>
#include <memory>
#include <stdexcept>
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
  sqlite3* handle() const { return db_; }
  const std::string& path() const { return path_; }
  [[noreturn]] void fail(const std::string& what) const;

 private:
  std::string path_;
  sqlite3* db_ = nullptr;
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
