#include "store/store.h"

#include <cstring>
#include <filesystem>
#include <fstream>

#include "store/sqlite.h"

namespace phri::server {
namespace {

using sql::exec;
using sql::Stmt;

Result<sqlite3*> open_connection(const std::string& path, int flags) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db, flags | SQLITE_OPEN_NOMUTEX, nullptr) != SQLITE_OK) {
    std::string msg = path + ": cannot open database: " + (db ? sqlite3_errmsg(db) : "no memory");
    sqlite3_close(db);
    return Status::IoError(msg);
  }
  sqlite3_busy_timeout(db, 10000);
  Status s = exec(db, "PRAGMA foreign_keys = ON");
  if (!s.ok()) {
    sqlite3_close(db);
    return s;
  }
  return db;
}

// Why a database file is refused at start, with what to do about it.
Status unusable_database(const std::string& path, const std::string& why) {
  return Status::FailedPrecondition(
      path + " is not a usable phri database (" + why +
      "); it was left unchanged: restore it from a backup, or move it aside to start with an "
      "empty database");
}

// Cheap checks of the bytes on disk before SQLite opens the file for writing: the SQLite header
// and whole pages. A missing or empty file is a new database.
Status check_database_file(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return Status::Ok();
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) return Status::IoError(path + ": cannot read its size: " + ec.message());
  if (size == 0) return Status::Ok();
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::IoError(path + ": cannot open for reading");
  unsigned char header[100] = {};
  in.read(reinterpret_cast<char*>(header), sizeof header);
  if (in.gcount() < static_cast<std::streamsize>(sizeof header) ||
      std::memcmp(header, "SQLite format 3", 16) != 0) {
    return unusable_database(path, "not an SQLite database file");
  }
  // Bytes 16-17: the page size, big-endian; 1 means 65536.
  uint32_t page = (uint32_t{header[16]} << 8) | header[17];
  if (page == 1) page = 65536;
  if (page < 512 || (page & (page - 1)) != 0) {
    return unusable_database(path, "its header is damaged");
  }
  if (size % page != 0) {
    return unusable_database(path, "it ends inside a page: the file was truncated");
  }
  return Status::Ok();
}

// Every page read and its structure checked (PRAGMA quick_check), before any write.
Status check_database_pages(sqlite3* db, const std::string& path) {
  Stmt st(db, "PRAGMA quick_check");
  if (!st.prepared()) return unusable_database(path, sqlite3_errmsg(db));
  std::string problems;
  int rc;
  while ((rc = st.step()) == SQLITE_ROW) {
    const std::string line = st.text(0);
    if (line == "ok") continue;
    if (!problems.empty()) problems += "; ";
    problems += line;
    if (problems.size() > 200) break;
  }
  if (rc != SQLITE_DONE && rc != SQLITE_ROW) return unusable_database(path, sqlite3_errmsg(db));
  if (!problems.empty()) return unusable_database(path, "damaged: " + problems);
  return Status::Ok();
}

}  // namespace

Store::Store(sqlite3* writer, std::string path) : path_(std::move(path)), writer_(writer) {}

Store::~Store() {
  for (sqlite3* db : pool_) sqlite3_close(db);
  exec(writer_, "PRAGMA wal_checkpoint(TRUNCATE)");
  sqlite3_close(writer_);
}

Result<std::unique_ptr<Store>> Store::open(const std::string& path,
                                           const std::vector<Migration>& migrations) {
  Status s = check_database_file(path);
  if (!s.ok()) return s;
  Result<sqlite3*> db = open_connection(path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  if (!db.ok()) return db.status();
  std::unique_ptr<Store> store(new Store(*db, path));
  // SQLite opens a file it may not write read-only without saying so; every write would fail.
  if (sqlite3_db_readonly(*db, "main") == 1) {
    return Status::FailedPrecondition(path +
                                      ": the database file is read-only; phri serve writes to it "
                                      "(fix its permissions or give a writable --data)");
  }
  // Read before anything is written: a damaged file is refused as it is, never rewritten.
  s = check_database_pages(*db, path);
  if (!s.ok()) return s;
  s = exec(*db, "PRAGMA journal_mode = WAL");
  if (s.ok()) s = exec(*db, "PRAGMA synchronous = NORMAL");
  if (!s.ok()) return s;
  Result<std::vector<int>> applied = apply_migrations(*db, migrations);
  if (!applied.ok()) return applied.status();
  return store;
}

Result<std::unique_ptr<Store::Reader>> Store::reader() {
  {
    std::lock_guard<std::mutex> lock(pool_mu_);
    if (!pool_.empty()) {
      sqlite3* db = pool_.back();
      pool_.pop_back();
      return std::make_unique<Reader>(this, db);
    }
  }
  Result<sqlite3*> db = open_connection(path_, SQLITE_OPEN_READONLY);
  if (!db.ok()) return db.status();
  return std::make_unique<Reader>(this, *db);
}

void Store::give_back(sqlite3* db) {
  std::lock_guard<std::mutex> lock(pool_mu_);
  pool_.push_back(db);
}

Result<std::vector<int>> Store::schema_versions() {
  auto r = reader();
  if (!r.ok()) return r.status();
  Stmt st((*r)->db(), "SELECT version FROM schema_migrations ORDER BY version");
  if (!st.prepared()) return st.error();
  std::vector<int> out;
  while (st.step() == SQLITE_ROW) out.push_back(st.i32(0));
  return out;
}

}  // namespace phri::server
