#include "store/migrations.h"

#include <algorithm>
#include <cctype>
#include <ctime>
#include <filesystem>
#include <set>

#include "phri/file_io.h"

namespace phri::server {
namespace {

namespace fs = std::filesystem;

// "0001_schema.sql" → 1; -1 when the name is not NNNN_*.sql.
int version_of(const std::string& name) {
  if (name.size() < 10 || name.compare(name.size() - 4, 4, ".sql") != 0) return -1;
  for (int i = 0; i < 4; ++i) {
    if (!std::isdigit(static_cast<unsigned char>(name[i]))) return -1;
  }
  if (name[4] != '_') return -1;
  return std::stoi(name.substr(0, 4));
}

Status exec(sqlite3* db, const std::string& sql, const std::string& what) {
  char* err = nullptr;
  if (sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
    std::string msg = what + ": " + (err ? err : "unknown error");
    sqlite3_free(err);
    return Status::Internal(msg);
  }
  return Status::Ok();
}

Result<std::set<int>> applied_versions(sqlite3* db) {
  Status s = exec(db,
                  "CREATE TABLE IF NOT EXISTS schema_migrations ("
                  "version INTEGER PRIMARY KEY, name TEXT NOT NULL, applied_at REAL NOT NULL)",
                  "schema_migrations");
  if (!s.ok()) return s;
  sqlite3_stmt* stmt = nullptr;
  if (sqlite3_prepare_v2(db, "SELECT version FROM schema_migrations", -1, &stmt, nullptr) !=
      SQLITE_OK) {
    return Status::Internal(std::string("schema_migrations: ") + sqlite3_errmsg(db));
  }
  std::set<int> out;
  while (sqlite3_step(stmt) == SQLITE_ROW) out.insert(sqlite3_column_int(stmt, 0));
  sqlite3_finalize(stmt);
  return out;
}

Status record(sqlite3* db, const Migration& m) {
  sqlite3_stmt* stmt = nullptr;
  if (sqlite3_prepare_v2(db,
                         "INSERT INTO schema_migrations(version, name, applied_at) "
                         "VALUES (?, ?, ?)",
                         -1, &stmt, nullptr) != SQLITE_OK) {
    return Status::Internal(std::string("schema_migrations: ") + sqlite3_errmsg(db));
  }
  sqlite3_bind_int(stmt, 1, m.version);
  sqlite3_bind_text(stmt, 2, m.name.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_double(stmt, 3, static_cast<double>(std::time(nullptr)));
  const int rc = sqlite3_step(stmt);
  sqlite3_finalize(stmt);
  if (rc != SQLITE_DONE) {
    return Status::Internal(std::string("schema_migrations: ") + sqlite3_errmsg(db));
  }
  return Status::Ok();
}

}  // namespace

Result<std::vector<Migration>> load_migrations(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return Status::NotFound(dir + ": no migrations folder");
  std::vector<Migration> out;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    const int version = version_of(name);
    if (version < 0 || !entry.is_regular_file()) continue;
    Result<std::string> sql = read_file(entry.path().string());
    if (!sql.ok()) return sql.status();
    out.push_back({version, name, std::move(sql.value())});
  }
  if (ec) return Status::IoError(dir + ": " + ec.message());
  if (out.empty()) return Status::InvalidArgument(dir + ": no NNNN_*.sql migrations");
  std::sort(out.begin(), out.end(),
            [](const Migration& a, const Migration& b) { return a.version < b.version; });
  for (size_t i = 1; i < out.size(); ++i) {
    if (out[i].version == out[i - 1].version) {
      return Status::InvalidArgument("migrations " + out[i - 1].name + " and " + out[i].name +
                                     " have the same version");
    }
  }
  return out;
}

Result<std::vector<int>> apply_migrations(sqlite3* db, const std::vector<Migration>& migrations) {
  Result<std::set<int>> applied = applied_versions(db);
  if (!applied.ok()) return applied.status();
  std::set<int> known;
  for (const Migration& m : migrations) known.insert(m.version);
  for (int v : *applied) {
    if (!known.count(v)) {
      return Status::FailedPrecondition(
          "the database records schema version " + std::to_string(v) +
          ", which this phri does not know: the data folder was written by a newer version");
    }
  }
  std::vector<int> now;
  for (const Migration& m : migrations) {
    if (applied->count(m.version)) continue;
    Status s = exec(db, "BEGIN IMMEDIATE", m.name);
    if (s.ok()) s = exec(db, m.sql, m.name);
    if (s.ok()) s = record(db, m);
    if (s.ok()) s = exec(db, "COMMIT", m.name);
    if (!s.ok()) {
      exec(db, "ROLLBACK", m.name);
      return s;
    }
    now.push_back(m.version);
  }
  return now;
}

}  // namespace phri::server
