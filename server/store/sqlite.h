// The store's SQLite helpers, shared by its table files (store/*.cc) and nothing else: a
// prepared statement with typed binds and column reads, a write transaction, and the errors
// the store returns. A Stmt or Transaction belongs to the thread that holds its connection.
#pragma once

#include <sqlite3.h>

#include <cmath>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "phri/status.h"

namespace phri::server::sql {

// One prepared statement; finalized when it goes out of scope.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) != SQLITE_OK) {
      error_ = sqlite3_errmsg(db);
      sqlite3_finalize(stmt_);
      stmt_ = nullptr;
    }
  }
  ~Stmt() { sqlite3_finalize(stmt_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  bool prepared() const { return stmt_ != nullptr; }
  Status error() const {
    return Status::Internal("database: " + (error_.empty() ? sqlite3_errmsg(db_) : error_));
  }

  Stmt& bind(int i, int64_t v) {
    if (stmt_) sqlite3_bind_int64(stmt_, i, v);
    return *this;
  }
  Stmt& bind(int i, int v) { return bind(i, static_cast<int64_t>(v)); }
  Stmt& bind(int i, double v) {
    if (stmt_) sqlite3_bind_double(stmt_, i, v);
    return *this;
  }
  Stmt& bind(int i, const std::string& v) {
    if (stmt_) sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& bind_blob(int i, const void* data, size_t size) {
    if (stmt_) sqlite3_bind_blob(stmt_, i, data, static_cast<int>(size), SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& bind_null(int i) {
    if (stmt_) sqlite3_bind_null(stmt_, i);
    return *this;
  }
  template <typename T>
  Stmt& bind_optional(int i, const std::optional<T>& v) {
    return v ? bind(i, *v) : bind_null(i);
  }

  // SQLITE_ROW, SQLITE_DONE or an error code.
  int step() { return stmt_ ? sqlite3_step(stmt_) : SQLITE_ERROR; }
  // Runs a statement that returns no rows.
  Status run() {
    if (!stmt_) return error();
    const int rc = step();
    return rc == SQLITE_DONE || rc == SQLITE_ROW ? Status::Ok() : error();
  }

  bool is_null(int c) const { return sqlite3_column_type(stmt_, c) == SQLITE_NULL; }
  int64_t i64(int c) const { return sqlite3_column_int64(stmt_, c); }
  int i32(int c) const { return sqlite3_column_int(stmt_, c); }
  double f64(int c) const { return sqlite3_column_double(stmt_, c); }
  std::string text(int c) const {
    const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, c));
    return p ? std::string(p, static_cast<size_t>(sqlite3_column_bytes(stmt_, c))) : "";
  }
  // NULL reads back as NaN: SQLite stores a bound NaN as NULL.
  double metric(int c) const { return is_null(c) ? std::nan("") : f64(c); }
  std::optional<double> opt_f64(int c) const {
    return is_null(c) ? std::nullopt : std::optional<double>(f64(c));
  }
  std::string blob(int c) const {
    const void* p = sqlite3_column_blob(stmt_, c);
    return p ? std::string(static_cast<const char*>(p),
                           static_cast<size_t>(sqlite3_column_bytes(stmt_, c)))
             : "";
  }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
  std::string error_;
};

// Runs SQL without results; Internal ("database: ...") on failure.
Status exec(sqlite3* db, const char* sql);

// A write transaction, rolled back unless committed.
class Transaction {
 public:
  explicit Transaction(sqlite3* db) : db_(db), status_(exec(db, "BEGIN IMMEDIATE")) {}
  ~Transaction() {
    if (status_.ok() && !done_) exec(db_, "ROLLBACK");
  }
  const Status& status() const { return status_; }
  Status commit() {
    done_ = true;
    Status s = exec(db_, "COMMIT");
    if (!s.ok()) exec(db_, "ROLLBACK");
    return s;
  }

 private:
  sqlite3* db_;
  Status status_;
  bool done_ = false;
};

// NotFound (field "id"): "<what> <id> does not exist".
Status not_found(const std::string& what, int64_t id);
// A JSON column; Internal when it does not parse.
Result<nlohmann::json> parse_json(const std::string& text);

// Runs one statement on the writer and says how many rows it changed.
Result<int64_t> run_counted(sqlite3* db, const char* sql);
// Runs an UPDATE on the writer and says whether it changed a row.
Result<bool> update_changed(sqlite3* db, Stmt& st);

}  // namespace phri::server::sql
