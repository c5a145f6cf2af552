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

namespace dmpc::eventlog {

class SqliteError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Database {
 public:
  enum class Mode { create, read_write, read_only };
  // create: a new file (an existing one is replaced). Throws SqliteError naming the file.
  Database(std::string path, Mode mode);
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;
  ~Database();

  void exec(std::string_view sql);  // one or more statements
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
