#include "store/backup.h"

#include <fcntl.h>
#include <sqlite3.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <thread>

#include "phri/file_io.h"

namespace phri::server {
namespace {

namespace fs = std::filesystem;

// Closes a connection when it goes out of scope.
struct Connection {
  sqlite3* db = nullptr;
  ~Connection() { sqlite3_close(db); }
  std::string error() const { return db ? sqlite3_errmsg(db) : "out of memory"; }
};

Status open(const std::string& path, int flags, Connection* out) {
  if (sqlite3_open_v2(path.c_str(), &out->db, flags, nullptr) != SQLITE_OK) {
    return Status::IoError(path + ": cannot open: " + out->error());
  }
  sqlite3_busy_timeout(out->db, 10000);
  return Status::Ok();
}

// Every page of src's main database into dest's, in one step: one read transaction, one snapshot.
// A busy or locked source (another connection holds a lock the backup needs) is tried again.
Status copy_pages(Connection& src, Connection& dest, BackupReport* report) {
  sqlite3_backup* backup = sqlite3_backup_init(dest.db, "main", src.db, "main");
  if (backup == nullptr) return Status::IoError("cannot start the backup: " + dest.error());
  int rc = SQLITE_OK;
  for (int tries = 0; tries < 1000; ++tries) {
    rc = sqlite3_backup_step(backup, -1);
    if (rc != SQLITE_BUSY && rc != SQLITE_LOCKED) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  report->pages = sqlite3_backup_pagecount(backup);
  sqlite3_backup_finish(backup);
  if (rc == SQLITE_DONE) return Status::Ok();
  const std::string why = sqlite3_errstr(rc);
  if (rc == SQLITE_NOTADB || rc == SQLITE_CORRUPT) {
    return Status::FailedPrecondition("the database cannot be copied: " + why);
  }
  return Status::IoError("the backup failed: " + why);
}

// PRAGMA integrity_check of the copy: "ok" or why not.
Status check_copy(Connection& dest) {
  sqlite3_stmt* st = nullptr;
  std::string result;
  if (sqlite3_prepare_v2(dest.db, "PRAGMA integrity_check", -1, &st, nullptr) == SQLITE_OK) {
    while (sqlite3_step(st) == SQLITE_ROW) {
      const unsigned char* text = sqlite3_column_text(st, 0);
      result += text ? reinterpret_cast<const char*>(text) : "";
    }
  } else {
    result = dest.error();
  }
  sqlite3_finalize(st);
  if (result == "ok") return Status::Ok();
  return Status::FailedPrecondition("the copy fails its integrity check: " + result);
}

// Flushes a file's bytes to the disk.
Status flush(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return Status::IoError(path + ": cannot open to flush");
  const bool ok = ::fsync(fd) == 0;
  ::close(fd);
  return ok ? Status::Ok() : Status::IoError(path + ": fsync failed");
}

Status backup_to(const std::string& db_path, const std::string& partial, BackupReport* report) {
  Connection src, dest;
  // Read-write without create: a reader of a WAL database may need to write its shared-memory
  // index; nothing of the database itself is written.
  Status s = open(db_path, SQLITE_OPEN_READWRITE, &src);
  if (s.ok()) s = open(partial, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, &dest);
  if (s.ok()) s = copy_pages(src, dest, report);
  if (s.ok()) s = check_copy(dest);
  return s;
}

}  // namespace

Result<BackupReport> backup_database(const std::string& db_path, const std::string& out_path) {
  const auto start = std::chrono::steady_clock::now();
  std::error_code ec;
  if (!fs::is_regular_file(db_path, ec)) {
    return Status::NotFound(db_path + ": no database to back up");
  }
  const std::string partial = out_path + ".partial";
  fs::remove(partial, ec);
  BackupReport report;
  Status s = backup_to(db_path, partial, &report);
  if (s.ok()) s = flush(partial);
  if (s.ok()) s = rename_durable(partial, out_path);
  if (!s.ok()) {
    fs::remove(partial, ec);
    fs::remove(partial + "-journal", ec);
    return s;
  }
  report.bytes = static_cast<int64_t>(fs::file_size(out_path, ec));
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace phri::server
