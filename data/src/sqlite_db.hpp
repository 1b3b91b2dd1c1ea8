#pragma once
// A thin RAII layer over the SQLite C API for the product catalog: one connection, prepared
// statements, and errors as Results that name the catalog file. Internal to the data module.
#include <sqlite3.h>

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/result.hpp"

namespace aeroasis::data_internal {

class Statement {
 public:
  Statement() = default;
  Statement(sqlite3_stmt* stmt, std::string source) : stmt_(stmt), source_(std::move(source)) {}
  Statement(Statement&& other) noexcept;
  Statement& operator=(Statement&& other) noexcept;
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  ~Statement();

  // Binds are 1-based, as in SQLite. A fresh Reset() clears the bindings too.
  Statement& Bind(int index, std::int64_t value);
  Statement& Bind(int index, double value);
  Statement& Bind(int index, std::string_view text);
  Statement& BindNull(int index);

  // Runs one step: true when a row is ready, false when done; an error names the catalog.
  Result<bool> Step();
  // Runs to completion (for statements that return no rows).
  Status Run();
  void Reset();

  std::int64_t Int(int column) const { return sqlite3_column_int64(stmt_, column); }
  double Real(int column) const { return sqlite3_column_double(stmt_, column); }
  bool IsNull(int column) const { return sqlite3_column_type(stmt_, column) == SQLITE_NULL; }
  std::string Text(int column) const;

 private:
  sqlite3_stmt* stmt_ = nullptr;
  std::string source_;  // the catalog path, for errors
};

class Database {
 public:
  // Opens (or, when `create`, creates) the database file at `path`.
  static Result<Database> Open(const std::string& path, bool create, int busy_timeout_ms);
  Database(Database&& other) noexcept;
  Database& operator=(Database&& other) noexcept;
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;
  ~Database();

  const std::string& path() const { return path_; }
  Result<Statement> Prepare(std::string_view sql);
  // Runs one or more statements that return no rows.
  Status Exec(const std::string& sql);
  // The first column of the first row of a query, as text ("" when there is no row).
  Result<std::string> QueryText(std::string_view sql);
  // The first column of every row of a query, as text.
  Result<std::vector<std::string>> QueryColumn(std::string_view sql);
  int Changes() const { return sqlite3_changes(db_); }
  std::int64_t LastInsertRowid() const { return sqlite3_last_insert_rowid(db_); }

 private:
  Database(sqlite3* db, std::string path) : db_(db), path_(std::move(path)) {}
  sqlite3* db_ = nullptr;
  std::string path_;
};

// Begin() starts a transaction (IMMEDIATE: takes the write lock now; DEFERRED: a read snapshot);
// the destructor rolls back one not committed, so an early error return never leaves it open.
class Transaction {
 public:
  explicit Transaction(Database& db) : db_(db) {}
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  ~Transaction();
  Status Begin(const char* mode = "IMMEDIATE");
  Status Commit();

 private:
  Database& db_;
  bool open_ = false;
};

}  // namespace aeroasis::data_internal
