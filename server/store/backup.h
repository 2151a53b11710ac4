// An online backup of a data folder's database (<data>/phri.db) with SQLite's backup API, taken
// while a server may be writing to it: the copy is one consistent snapshot of the database (all
// pages copied inside one read transaction, which in WAL mode never blocks the server's writes).
// The datasets/ and jobs/ folders are plain files written once under a temporary name and renamed,
// so a restore is the copy as the folder's phri.db with those folders copied beside it
// (docs/reliability.md#online-backup).
#pragma once

#include <cstdint>
#include <string>

#include "phri/status.h"

namespace phri::server {

struct BackupReport {
  int64_t pages = 0;
  int64_t bytes = 0;
  double seconds = 0;
};

// Copies the database db_path to out_path: written as "<out_path>.partial" first, checked with
// PRAGMA integrity_check, flushed and renamed, so out_path is either the whole snapshot or left as
// it was. NotFound when db_path does not exist; FailedPrecondition when it is not a database or
// the copy fails its check; IoError when out_path cannot be written (the partial file is
// removed).
Result<BackupReport> backup_database(const std::string& db_path, const std::string& out_path);

}  // namespace phri::server
