#include "store/sqlite.h"

namespace phri::server::sql {

using nlohmann::json;

Status exec(sqlite3* db, const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    std::string msg = std::string("database: ") + (err ? err : sqlite3_errmsg(db));
    sqlite3_free(err);
    return Status::Internal(msg);
  }
  return Status::Ok();
}

Status not_found(const std::string& what, int64_t id) {
  return Status::NotFound(what + " " + std::to_string(id) + " does not exist").with_field("id");
}

Result<json> parse_json(const std::string& text) {
  json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return Status::Internal("database: stored JSON does not parse");
  return j;
}

// Runs one statement on the writer and says how many rows it changed.
Result<int64_t> run_counted(sqlite3* db, const char* sql) {
  Stmt st(db, sql);
  Status s = st.run();
  if (!s.ok()) return s;
  return static_cast<int64_t>(sqlite3_changes(db));
}

// Runs an UPDATE on the writer and says whether it changed a row.
Result<bool> update_changed(sqlite3* db, Stmt& st) {
  Status s = st.run();
  if (!s.ok()) return s;
  return sqlite3_changes(db) > 0;
}

}  // namespace phri::server::sql
