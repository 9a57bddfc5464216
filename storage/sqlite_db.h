// Private to gyrocal::storage: a thin RAII layer over one sqlite3 connection with a
// cache of prepared statements. Every SQL text goes through Prepare (no sqlite3_exec of
// data-bearing SQL); values are bound, never spliced into SQL.
//
// Not thread-safe: SqliteStore serialises all use of a Db with its mutex.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "gyrocal/common/status.h"

namespace gyrocal::storage::internal {

// Maps an SQLite result code to a Status: UNIQUE/PRIMARY KEY → ALREADY_EXISTS,
// FOREIGN KEY → NOT_FOUND, trigger RAISE → FAILED_PRECONDITION, BUSY/LOCKED →
// UNAVAILABLE, CORRUPT/NOTADB → DATA_LOSS, anything else → INTERNAL.
Status SqliteError(sqlite3* db, int rc, std::string_view what);

// A cached prepared statement in use: resets and clears its bindings on destruction.
class Stmt {
 public:
  Stmt(sqlite3* db, sqlite3_stmt* s) : db_(db), s_(s) {}
  ~Stmt();
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  // Bind to 1-based parameter `i`.
  Stmt& Bind(int i, std::int64_t v);
  Stmt& Bind(int i, int v) { return Bind(i, static_cast<std::int64_t>(v)); }
  Stmt& Bind(int i, double v);
  Stmt& Bind(int i, std::string_view v);
  Stmt& Bind(int i, const std::string& v) { return Bind(i, std::string_view(v)); }
  Stmt& Bind(int i, const char* v) { return Bind(i, std::string_view(v)); }
  Stmt& BindNull(int i);
  Stmt& Bind(int i, const std::optional<double>& v) { return v ? Bind(i, *v) : BindNull(i); }
  Stmt& Bind(int i, const std::optional<std::int64_t>& v) { return v ? Bind(i, *v) : BindNull(i); }
  // Empty text is bound as NULL (for optional references such as station_id).
  Stmt& BindTextOrNull(int i, std::string_view v) { return v.empty() ? BindNull(i) : Bind(i, v); }

  // true: a row is available; false: done. A failed bind is reported here.
  Result<bool> Step();
  // Runs to completion, ignoring rows.
  Status Run();

  bool IsNull(int col) const { return sqlite3_column_type(s_, col) == SQLITE_NULL; }
  std::int64_t Int(int col) const { return sqlite3_column_int64(s_, col); }
  double Double(int col) const { return sqlite3_column_double(s_, col); }
  std::string Text(int col) const;
  std::optional<double> OptDouble(int col) const {
    return IsNull(col) ? std::nullopt : std::optional<double>(Double(col));
  }
  std::optional<std::int64_t> OptInt(int col) const {
    return IsNull(col) ? std::nullopt : std::optional<std::int64_t>(Int(col));
  }

 private:
  sqlite3* db_;
  sqlite3_stmt* s_;
  int bind_rc_ = SQLITE_OK;
};

class Db {
 public:
  // Opens (creating) the file with the connection settings of docs/storage.md.
  static Result<std::unique_ptr<Db>> Open(const std::string& path);
  ~Db();
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;

  // A prepared statement for `sql`, compiled once and cached by its text.
  Result<std::unique_ptr<Stmt>> Prepare(const std::string& sql);
  // Runs one statement without results (DDL, BEGIN/COMMIT) through Prepare.
  Status Exec(const std::string& sql);
  // Runs a script of several statements (migrations only: fixed text, no data).
  Status ExecScript(const std::string& sql);
  std::int64_t LastInsertId() const { return sqlite3_last_insert_rowid(db_); }
  sqlite3* raw() const { return db_; }

 private:
  explicit Db(sqlite3* db) : db_(db) {}
  sqlite3* db_;
  std::map<std::string, sqlite3_stmt*, std::less<>> cache_;
};

}  // namespace gyrocal::storage::internal
