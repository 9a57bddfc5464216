#include "sqlite_db.h"

#include <string>

namespace gyrocal::storage::internal {

Status SqliteError(sqlite3* db, int rc, std::string_view what) {
  std::string msg = std::string(what) + ": " + (db ? sqlite3_errmsg(db) : sqlite3_errstr(rc));
  switch (rc) {
    case SQLITE_CONSTRAINT_UNIQUE:
    case SQLITE_CONSTRAINT_PRIMARYKEY:
      return AlreadyExistsError(std::move(msg));
    case SQLITE_CONSTRAINT_FOREIGNKEY:
      return NotFoundError(std::move(msg));
    case SQLITE_CONSTRAINT_TRIGGER:
      return FailedPreconditionError(std::move(msg));
    case SQLITE_CONSTRAINT_CHECK:
    case SQLITE_CONSTRAINT_NOTNULL:
      return InvalidArgumentError(std::move(msg));
    default:
      break;
  }
  switch (rc & 0xff) {
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      return UnavailableError(std::move(msg));
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      return DataLossError(std::move(msg));
    case SQLITE_CANTOPEN:
      return NotFoundError(std::move(msg));
    default:
      return InternalError(std::move(msg));
  }
}

Stmt::~Stmt() {
  sqlite3_reset(s_);
  sqlite3_clear_bindings(s_);
}

Stmt& Stmt::Bind(int i, std::int64_t v) {
  if (bind_rc_ == SQLITE_OK) bind_rc_ = sqlite3_bind_int64(s_, i, v);
  return *this;
}
Stmt& Stmt::Bind(int i, double v) {
  if (bind_rc_ == SQLITE_OK) bind_rc_ = sqlite3_bind_double(s_, i, v);
  return *this;
}
Stmt& Stmt::Bind(int i, std::string_view v) {
  // SQLITE_TRANSIENT: SQLite copies, so the caller's string may die before Step.
  if (bind_rc_ == SQLITE_OK) {
    bind_rc_ = sqlite3_bind_text64(s_, i, v.data(), v.size(), SQLITE_TRANSIENT, SQLITE_UTF8);
  }
  return *this;
}
Stmt& Stmt::BindNull(int i) {
  if (bind_rc_ == SQLITE_OK) bind_rc_ = sqlite3_bind_null(s_, i);
  return *this;
}

Result<bool> Stmt::Step() {
  if (bind_rc_ != SQLITE_OK) return SqliteError(db_, bind_rc_, "bind");
  const int rc = sqlite3_step(s_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  // The extended code tells UNIQUE from FOREIGN KEY violations.
  return SqliteError(db_, sqlite3_extended_errcode(db_), sqlite3_sql(s_));
}

Status Stmt::Run() {
  while (true) {
    GYROCAL_ASSIGN_OR_RETURN(const bool row, Step());
    if (!row) return Status::Ok();
  }
}

std::string Stmt::Text(int col) const {
  const unsigned char* p = sqlite3_column_text(s_, col);
  const int n = sqlite3_column_bytes(s_, col);
  return p ? std::string(reinterpret_cast<const char*>(p), static_cast<std::size_t>(n))
           : std::string();
}

Result<std::unique_ptr<Db>> Db::Open(const std::string& path) {
  sqlite3* raw = nullptr;
  const int rc =
      sqlite3_open_v2(path.c_str(), &raw,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr);
  if (rc != SQLITE_OK) {
    Status s = SqliteError(raw, rc, "open '" + path + "'");
    sqlite3_close(raw);
    return s;
  }
  sqlite3_extended_result_codes(raw, 1);
  std::unique_ptr<Db> db(new Db(raw));
  // The store serialises its own writers; the timeout covers other processes (verify).
  sqlite3_busy_timeout(raw, 5000);
  // Reads: a 64 MiB page cache and the file memory-mapped (256 MiB), so a trend or list
  // query over a warm database does not copy every page through read(); writes still go
  // through the WAL with synchronous=FULL.
  for (const char* pragma :
       {"PRAGMA journal_mode=WAL", "PRAGMA synchronous=FULL", "PRAGMA foreign_keys=ON",
        "PRAGMA cache_size=-65536", "PRAGMA mmap_size=268435456"}) {
    GYROCAL_RETURN_IF_ERROR(db->Exec(pragma).WithContext(path));
  }
  return db;
}

Db::~Db() {
  for (auto& [sql, s] : cache_) sqlite3_finalize(s);
  sqlite3_close(db_);
}

Result<std::unique_ptr<Stmt>> Db::Prepare(const std::string& sql) {
  auto it = cache_.find(sql);
  if (it == cache_.end()) {
    sqlite3_stmt* s = nullptr;
    const int rc = sqlite3_prepare_v3(db_, sql.c_str(), static_cast<int>(sql.size()),
                                      SQLITE_PREPARE_PERSISTENT, &s, nullptr);
    if (rc != SQLITE_OK) return SqliteError(db_, rc, "prepare '" + sql + "'");
    it = cache_.emplace(sql, s).first;
  }
  return std::make_unique<Stmt>(db_, it->second);
}

Status Db::Exec(const std::string& sql) {
  GYROCAL_ASSIGN_OR_RETURN(std::unique_ptr<Stmt> s, Prepare(sql));
  return s->Run();
}

Status Db::ExecScript(const std::string& sql) {
  char* err = nullptr;
  const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    Status s = SqliteError(db_, rc, std::string("migration: ") + (err ? err : ""));
    sqlite3_free(err);
    return s;
  }
  return Status::Ok();
}

}  // namespace gyrocal::storage::internal
