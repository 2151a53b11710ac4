// Schema migrations (docs/api.md): files migrations/NNNN_name.sql, applied in version
// order, each in its own transaction, and recorded in the table schema_migrations, so that a data
// folder made by an older phri upgrades in place at start. Not thread-safe: run before the store is
// shared.
#pragma once

#include <sqlite3.h>

#include <string>
#include <vector>

#include "phri/status.h"

namespace phri::server {

struct Migration {
  int version = 0;   // NNNN
  std::string name;  // the file name, e.g. "0001_schema.sql"
  std::string sql;
};

// The NNNN_*.sql files of dir, by version. InvalidArgument for a duplicate version or a folder
// without migrations; IoError for unreadable files. Other files are ignored.
Result<std::vector<Migration>> load_migrations(const std::string& dir);

// Applies every migration newer than the database's recorded versions, in order. Returns the
// versions applied now (empty when the schema is current). FailedPrecondition when the
// database records a version this list does not know (a data folder of a newer phri).
Result<std::vector<int>> apply_migrations(sqlite3* db, const std::vector<Migration>& migrations);

}  // namespace phri::server
