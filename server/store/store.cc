#include "store/store.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace phri::server {
namespace {

using nlohmann::json;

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

Status exec(sqlite3* db, const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    std::string msg = std::string("database: ") + (err ? err : sqlite3_errmsg(db));
    sqlite3_free(err);
    return Status::Internal(msg);
  }
  return Status::Ok();
}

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

Status not_found(const std::string& what, int64_t id) {
  return Status::NotFound(what + " " + std::to_string(id) + " does not exist").with_field("id");
}

Result<json> parse_json(const std::string& text) {
  json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return Status::Internal("database: stored JSON does not parse");
  return j;
}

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

// --- rows -----------------------------------------------------------------------------------

constexpr const char* kDatasetColumns =
    "id, name, source, params, dt, obs_dim, act_dim, trajectories, splits, created_at";

Result<DatasetRecord> dataset_row(const Stmt& st) {
  DatasetRecord d;
  d.id = st.i64(0);
  d.name = st.text(1);
  d.source = st.text(2);
  Result<json> params = parse_json(st.text(3));
  if (!params.ok()) return params.status();
  d.params = *params;
  d.dt = st.f64(4);
  d.obs_dim = st.i32(5);
  d.act_dim = st.i32(6);
  d.trajectories = st.i32(7);
  Result<json> splits = parse_json(st.text(8));
  if (!splits.ok()) return splits.status();
  d.splits = *splits;
  d.created_at = st.f64(9);
  return d;
}

// Sweeps with the state and counts derived from their jobs. ?1: a sweep id or NULL.
constexpr const char* kSweepView = R"SQL(
WITH c AS (
  SELECT sweep_id,
    SUM(state = 'queued') AS q, SUM(state = 'running') AS r, SUM(state = 'succeeded') AS s,
    SUM(state = 'failed') AS f, SUM(state = 'cancelled') AS x,
    SUM(CASE WHEN state IN ('succeeded', 'failed', 'cancelled') THEN 1.0 ELSE progress END)
      AS done,
    SUM(CASE WHEN state IN ('failed', 'cancelled') THEN 0.0
             WHEN state = 'succeeded' THEN 1.0 ELSE progress END) AS trained,
    MIN(started_at) AS first_start, MAX(finished_at) AS last_end
  FROM jobs WHERE (?1 IS NULL OR sweep_id = ?1) GROUP BY sweep_id),
v AS (
  SELECT w.id, w.name, w.dataset_id, w.preset, w.config, w.overrides, w.conditions, w.seeds,
    w.created_at, w.notes, w.tags, IFNULL(c.q, 0) AS q, IFNULL(c.r, 0) AS r, IFNULL(c.s, 0) AS s,
    IFNULL(c.f, 0) AS f, IFNULL(c.x, 0) AS x, IFNULL(c.done, 0) AS done,
    IFNULL(c.trained, 0) AS trained, c.first_start,
    CASE WHEN IFNULL(c.q, 0) + IFNULL(c.r, 0) > 0 THEN NULL ELSE c.last_end END AS last_end,
    CASE WHEN IFNULL(c.r, 0) > 0 THEN 'running'
         WHEN IFNULL(c.q, 0) > 0 AND IFNULL(c.s, 0) + IFNULL(c.f, 0) + IFNULL(c.x, 0) > 0
           THEN 'running'
         WHEN IFNULL(c.q, 0) > 0 THEN 'queued'
         WHEN IFNULL(c.f, 0) > 0 THEN 'failed'
         WHEN IFNULL(c.x, 0) > 0 THEN 'cancelled'
         ELSE 'succeeded' END AS state
  FROM sweeps w LEFT JOIN c ON c.sweep_id = w.id WHERE (?1 IS NULL OR w.id = ?1))
)SQL";

Result<SweepRecord> sweep_row(const Stmt& st) {
  SweepRecord w;
  w.id = st.i64(0);
  w.name = st.text(1);
  w.dataset_id = st.i64(2);
  w.preset = st.text(3);
  Result<json> config = parse_json(st.text(4));
  Result<json> overrides = parse_json(st.text(5));
  Result<json> conditions = parse_json(st.text(6));
  Result<json> seeds = parse_json(st.text(7));
  if (!config.ok() || !overrides.ok() || !conditions.ok() || !seeds.ok()) {
    return Status::Internal("database: sweep " + std::to_string(w.id) + " has unreadable JSON");
  }
  w.config = *config;
  w.overrides = *overrides;
  for (const json& c : *conditions) w.conditions.push_back(c.get<std::string>());
  for (const json& s : *seeds) w.seeds.push_back(s.get<uint64_t>());
  w.created_at = st.f64(8);
  w.counts.queued = st.i64(9);
  w.counts.running = st.i64(10);
  w.counts.succeeded = st.i64(11);
  w.counts.failed = st.i64(12);
  w.counts.cancelled = st.i64(13);
  w.work_done = st.f64(14);
  w.trained_work = st.f64(15);
  w.started_at = st.opt_f64(16);
  w.finished_at = st.opt_f64(17);
  w.state = st.text(18);
  w.notes = st.text(19);
  Result<json> tags = parse_json(st.text(20));
  if (tags.ok() && tags->is_array()) {
    for (const json& t : *tags) w.tags.push_back(t.get<std::string>());
  }
  return w;
}

constexpr const char* kSweepColumns =
    "id, name, dataset_id, preset, config, overrides, conditions, seeds, created_at, q, r, s, f, "
    "x, done, trained, first_start, last_end, state, notes, tags";

constexpr const char* kJobSelect = R"SQL(
SELECT j.id, j.sweep_id, w.dataset_id, j.condition, j.seed, j.state, j.progress, j.epoch,
  j.error, j.attempts, w.config, j.created_at, j.started_at, j.finished_at, j.checkpoint_etag,
  t.obs_mse, t.action_mse, t.policy_mse, t.job_id, t.open_loop
FROM jobs j JOIN sweeps w ON w.id = j.sweep_id LEFT JOIN test_results t ON t.job_id = j.id
)SQL";

SplitMetrics split_metrics(double obs, double action, double policy) {
  SplitMetrics m;
  m.obs_mse = obs;
  m.action_mse = action;
  m.policy_mse = policy;
  return m;
}

// The open-loop curves of a SplitMetrics as stored (migration 0006), and back. A NULL or
// unreadable column leaves them empty.
std::string open_loop_text(const SplitMetrics& m) {
  const json j = to_json(m);
  return json{{"rollout_obs_mse", j["rollout_obs_mse"]},
              {"dyn_rollout_obs_mse", j["dyn_rollout_obs_mse"]}}
      .dump();
}

void read_open_loop(const Stmt& st, int column, SplitMetrics& m) {
  if (st.is_null(column)) return;
  json j = json::parse(st.text(column), nullptr, false);
  if (!j.is_object()) return;
  j["obs_mse"] = m.obs_mse;
  j["action_mse"] = m.action_mse;
  j["policy_mse"] = m.policy_mse;
  Result<SplitMetrics> parsed = split_metrics_from_json(j);
  if (parsed.ok()) m = std::move(*parsed);
}

Result<JobRecord> job_row(const Stmt& st) {
  JobRecord j;
  j.id = st.i64(0);
  j.sweep_id = st.i64(1);
  j.dataset_id = st.i64(2);
  j.condition = st.text(3);
  j.seed = static_cast<uint64_t>(st.i64(4));
  const std::optional<JobState> state = parse_job_state(st.text(5));
  if (!state) return Status::Internal("database: job " + std::to_string(j.id) + " bad state");
  j.state = *state;
  j.progress = st.f64(6);
  j.epoch = st.i32(7);
  j.error = st.text(8);
  j.attempts = st.i32(9);
  Result<json> config = parse_json(st.text(10));
  if (!config.ok()) return config.status();
  j.config = *config;
  j.created_at = st.f64(11);
  j.started_at = st.opt_f64(12);
  j.finished_at = st.opt_f64(13);
  j.checkpoint_etag = st.text(14);
  if (!st.is_null(18)) {
    j.test = split_metrics(st.metric(15), st.metric(16), st.metric(17));
    read_open_loop(st, 19, *j.test);
  }
  return j;
}

// Every row a job query gives.
Result<std::vector<JobRecord>> job_rows(Stmt& st) {
  std::vector<JobRecord> out;
  int rc;
  while ((rc = st.step()) == SQLITE_ROW) {
    Result<JobRecord> j = job_row(st);
    if (!j.ok()) return j.status();
    out.push_back(std::move(*j));
  }
  if (rc != SQLITE_DONE) return st.error();
  return out;
}

Status insert_epoch(sqlite3* db, int64_t job_id, const EpochRecord& e) {
  Stmt st(db,
          "INSERT OR REPLACE INTO epochs(job_id, epoch, loss, val_obs_mse, val_action_mse, "
          "val_policy_mse, seconds, val_open_loop) VALUES (?, ?, ?, ?, ?, ?, ?, ?)");
  st.bind(1, job_id)
      .bind(2, e.epoch)
      .bind(3, e.loss)
      .bind(4, e.val.obs_mse)
      .bind(5, e.val.action_mse)
      .bind(6, e.val.policy_mse)
      .bind(7, e.seconds)
      .bind(8, open_loop_text(e.val));
  return st.run();
}

Status delete_results(sqlite3* db, int64_t job_id) {
  for (const char* sql :
       {"DELETE FROM epochs WHERE job_id = ?", "DELETE FROM latents WHERE job_id = ?",
        "DELETE FROM test_results WHERE job_id = ?", "DELETE FROM separability WHERE job_id = ?"}) {
    Stmt st(db, sql);
    Status s = st.bind(1, job_id).run();
    if (!s.ok()) return s;
  }
  return Status::Ok();
}

Status insert_separability(sqlite3* db, int64_t job_id, const LatentSeparability& s) {
  Stmt st(db, "INSERT OR REPLACE INTO separability(job_id, silhouette, knn) VALUES (?, ?, ?)");
  return st.bind(1, job_id).bind_optional(2, s.silhouette).bind(3, knn_to_json(s.knn).dump()).run();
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

}  // namespace

const char* to_string(JobState state) {
  switch (state) {
    case JobState::kQueued:
      return "queued";
    case JobState::kRunning:
      return "running";
    case JobState::kSucceeded:
      return "succeeded";
    case JobState::kFailed:
      return "failed";
    case JobState::kCancelled:
      return "cancelled";
  }
  return "queued";
}

std::optional<JobState> parse_job_state(const std::string& text) {
  for (JobState s : {JobState::kQueued, JobState::kRunning, JobState::kSucceeded, JobState::kFailed,
                     JobState::kCancelled}) {
    if (text == to_string(s)) return s;
  }
  return std::nullopt;
}

bool is_final(JobState state) {
  return state == JobState::kSucceeded || state == JobState::kFailed ||
         state == JobState::kCancelled;
}

// --- connections ------------------------------------------------------------------------------

class Store::Reader {
 public:
  Reader(Store* store, sqlite3* db) : store_(store), db_(db) {}
  ~Reader() { store_->give_back(db_); }
  sqlite3* db() const { return db_; }

 private:
  Store* store_;
  sqlite3* db_;
};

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

// --- datasets ---------------------------------------------------------------------------------

namespace {

Status key_in_use(const std::string& message) {
  return Status::FailedPrecondition(message).with_field("Idempotency-Key");
}

// The request hash and dataset id recorded for key, or nullopt.
Result<std::optional<std::pair<std::string, int64_t>>> find_dataset_key(sqlite3* db,
                                                                        const std::string& key) {
  Stmt st(db, "SELECT request_hash, dataset_id FROM dataset_idempotency_keys WHERE key = ?");
  if (!st.prepared()) return st.error();
  st.bind(1, key);
  const int rc = st.step();
  if (rc == SQLITE_DONE) return std::optional<std::pair<std::string, int64_t>>();
  if (rc != SQLITE_ROW) return st.error();
  return std::optional<std::pair<std::string, int64_t>>(std::make_pair(st.text(0), st.i64(1)));
}

}  // namespace

Result<std::optional<int64_t>> Store::dataset_for_key(const IdempotencyKey& key) {
  auto r = reader();
  if (!r.ok()) return r.status();
  Result<std::optional<std::pair<std::string, int64_t>>> found =
      find_dataset_key((*r)->db(), key.key);
  if (!found.ok()) return found.status();
  if (!found->has_value()) return std::optional<int64_t>();
  if ((*found)->first != key.request_hash) {
    return key_in_use("this Idempotency-Key was used before with a different request");
  }
  return std::optional<int64_t>((*found)->second);
}

Result<int64_t> Store::insert_dataset(const DatasetRecord& d,
                                      const std::function<Status(int64_t)>& place,
                                      const IdempotencyKey& key) {
  std::lock_guard<std::mutex> lock(write_mu_);
  Transaction tx(writer_);
  if (!tx.status().ok()) return tx.status();
  if (!key.key.empty()) {
    Result<std::optional<std::pair<std::string, int64_t>>> found =
        find_dataset_key(writer_, key.key);
    if (!found.ok()) return found.status();
    if (found->has_value()) {
      return key_in_use(
          "a request with this Idempotency-Key was made at the same time; send this one again "
          "for that request's answer");
    }
  }
  Stmt st(writer_,
          "INSERT INTO datasets(name, source, params, dt, obs_dim, act_dim, trajectories, "
          "splits, created_at) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)");
  st.bind(1, d.name)
      .bind(2, d.source)
      .bind(3, d.params.dump())
      .bind(4, d.dt)
      .bind(5, d.obs_dim)
      .bind(6, d.act_dim)
      .bind(7, d.trajectories)
      .bind(8, d.splits.dump())
      .bind(9, d.created_at);
  Status s = st.run();
  if (!s.ok()) return s;
  const int64_t id = sqlite3_last_insert_rowid(writer_);
  if (!key.key.empty()) {
    Stmt k(writer_,
           "INSERT INTO dataset_idempotency_keys(key, request_hash, dataset_id, created_at) "
           "VALUES (?, ?, ?, ?)");
    s = k.bind(1, key.key).bind(2, key.request_hash).bind(3, id).bind(4, d.created_at).run();
    if (!s.ok()) return s;
  }
  if (place) {
    s = place(id);
    if (!s.ok()) return s;
  }
  s = tx.commit();
  if (!s.ok()) return s;
  return id;
}

Result<DatasetRecord> Store::dataset(int64_t id) {
  auto r = reader();
  if (!r.ok()) return r.status();
  const std::string sql = std::string("SELECT ") + kDatasetColumns + " FROM datasets WHERE id = ?";
  Stmt st((*r)->db(), sql.c_str());
  if (!st.prepared()) return st.error();
  st.bind(1, id);
  const int rc = st.step();
  if (rc == SQLITE_DONE) return not_found("dataset", id);
  if (rc != SQLITE_ROW) return st.error();
  return dataset_row(st);
}

Result<Listing<DatasetRecord>> Store::datasets(const Page& page) {
  auto r = reader();
  if (!r.ok()) return r.status();
  Listing<DatasetRecord> out;
  {
    Stmt st((*r)->db(), "SELECT COUNT(*) FROM datasets");
    if (st.step() != SQLITE_ROW) return st.error();
    out.total = st.i64(0);
  }
  const std::string sql =
      std::string("SELECT ") + kDatasetColumns + " FROM datasets ORDER BY id LIMIT ? OFFSET ?";
  Stmt st((*r)->db(), sql.c_str());
  if (!st.prepared()) return st.error();
  st.bind(1, page.limit).bind(2, page.offset);
  int rc;
  while ((rc = st.step()) == SQLITE_ROW) {
    Result<DatasetRecord> d = dataset_row(st);
    if (!d.ok()) return d.status();
    out.items.push_back(std::move(*d));
  }
  if (rc != SQLITE_DONE) return st.error();
  return out;
}

// --- sweeps -----------------------------------------------------------------------------------

Result<CreatedSweep> Store::create_sweep(const NewSweep& n) {
  int64_t sweep_id = 0;
  bool replayed = false;
  {
    std::lock_guard<std::mutex> lock(write_mu_);
    Transaction tx(writer_);
    if (!tx.status().ok()) return tx.status();
    if (!n.idempotency_key.empty()) {
      Stmt st(writer_, "SELECT request_hash, sweep_id FROM idempotency_keys WHERE key = ?");
      st.bind(1, n.idempotency_key);
      const int rc = st.step();
      if (rc == SQLITE_ROW) {
        if (st.text(0) != n.request_hash) {
          return Status::FailedPrecondition(
                     "this Idempotency-Key was used before with a different request")
              .with_field("Idempotency-Key");
        }
        sweep_id = st.i64(1);
        replayed = true;
      } else if (rc != SQLITE_DONE) {
        return st.error();
      }
    }
    if (!replayed) {
      {
        Stmt st(writer_, "SELECT 1 FROM datasets WHERE id = ?");
        st.bind(1, n.dataset_id);
        const int rc = st.step();
        if (rc == SQLITE_DONE) {
          return Status::NotFound("dataset " + std::to_string(n.dataset_id) + " does not exist")
              .with_field("dataset_id");
        }
        if (rc != SQLITE_ROW) return st.error();
      }
      json conditions = n.conditions;
      json seeds = n.seeds;
      Stmt st(writer_,
              "INSERT INTO sweeps(name, dataset_id, preset, config, overrides, conditions, seeds, "
              "created_at) VALUES (?, ?, ?, ?, ?, ?, ?, ?)");
      st.bind(1, n.name)
          .bind(2, n.dataset_id)
          .bind(3, n.preset)
          .bind(4, n.config.dump())
          .bind(5, n.overrides.dump())
          .bind(6, conditions.dump())
          .bind(7, seeds.dump())
          .bind(8, n.created_at);
      Status s = st.run();
      if (!s.ok()) return s;
      sweep_id = sqlite3_last_insert_rowid(writer_);
      const double now = n.created_at;
      for (const std::string& condition : n.conditions) {
        for (uint64_t seed : n.seeds) {
          Stmt job(writer_,
                   "INSERT INTO jobs(sweep_id, condition, seed, state, created_at) "
                   "VALUES (?, ?, ?, 'queued', ?)");
          s = job.bind(1, sweep_id)
                  .bind(2, condition)
                  .bind(3, static_cast<int64_t>(seed))
                  .bind(4, now)
                  .run();
          if (!s.ok()) return s;
        }
      }
      if (!n.idempotency_key.empty()) {
        Stmt key(writer_,
                 "INSERT INTO idempotency_keys(key, request_hash, sweep_id, created_at) "
                 "VALUES (?, ?, ?, ?)");
        s = key.bind(1, n.idempotency_key)
                .bind(2, n.request_hash)
                .bind(3, sweep_id)
                .bind(4, now)
                .run();
        if (!s.ok()) return s;
      }
    }
    Status s = tx.commit();
    if (!s.ok()) return s;
  }
  Result<SweepRecord> sweep = this->sweep(sweep_id);
  if (!sweep.ok()) return sweep.status();
  Result<std::vector<int64_t>> jobs = sweep_job_ids(sweep_id);
  if (!jobs.ok()) return jobs.status();
  return CreatedSweep{std::move(*sweep), std::move(*jobs), replayed};
}

Result<SweepRecord> Store::sweep(int64_t id) {
  auto r = reader();
  if (!r.ok()) return r.status();
  const std::string sql = std::string(kSweepView) + "SELECT " + kSweepColumns + " FROM v";
  Stmt st((*r)->db(), sql.c_str());
  if (!st.prepared()) return st.error();
  st.bind(1, id);
  const int rc = st.step();
  if (rc == SQLITE_DONE) return not_found("sweep", id);
  if (rc != SQLITE_ROW) return st.error();
  return sweep_row(st);
}

Result<Listing<SweepRecord>> Store::sweeps(const std::optional<std::string>& state,
                                           const Page& page, const std::optional<std::string>& tag,
                                           bool descending) {
  auto r = reader();
  if (!r.ok()) return r.status();
  Listing<SweepRecord> out;
  constexpr const char* kWhere =
      " FROM v WHERE (?2 IS NULL OR state = ?2) AND (?5 IS NULL OR EXISTS (SELECT 1 FROM "
      "json_each(v.tags) WHERE value = ?5))";
  {
    const std::string sql = std::string(kSweepView) + "SELECT COUNT(*)" + kWhere;
    Stmt st((*r)->db(), sql.c_str());
    if (!st.prepared()) return st.error();
    st.bind_null(1).bind_optional(2, state).bind_optional(5, tag);
    if (st.step() != SQLITE_ROW) return st.error();
    out.total = st.i64(0);
  }
  const std::string sql = std::string(kSweepView) + "SELECT " + kSweepColumns + kWhere +
                          (descending ? " ORDER BY id DESC" : " ORDER BY id") +
                          " LIMIT ?3 OFFSET ?4";
  Stmt st((*r)->db(), sql.c_str());
  if (!st.prepared()) return st.error();
  st.bind_null(1)
      .bind_optional(2, state)
      .bind(3, page.limit)
      .bind(4, page.offset)
      .bind_optional(5, tag);
  int rc;
  while ((rc = st.step()) == SQLITE_ROW) {
    Result<SweepRecord> w = sweep_row(st);
    if (!w.ok()) return w.status();
    out.items.push_back(std::move(*w));
  }
  if (rc != SQLITE_DONE) return st.error();
  return out;
}

Status Store::update_sweep(int64_t id, const std::optional<std::string>& name,
                           const std::optional<std::string>& notes,
                           const std::optional<std::vector<std::string>>& tags) {
  std::lock_guard<std::mutex> lock(write_mu_);
  Stmt st(writer_,
          "UPDATE sweeps SET name = IFNULL(?2, name), notes = IFNULL(?3, notes), "
          "tags = IFNULL(?4, tags) WHERE id = ?1");
  if (!st.prepared()) return st.error();
  std::optional<std::string> tag_text;
  if (tags) tag_text = json(*tags).dump();
  Status s = st.bind(1, id)
                 .bind_optional(2, name)
                 .bind_optional(3, notes)
                 .bind_optional(4, tag_text)
                 .run();
  if (!s.ok()) return s;
  if (sqlite3_changes(writer_) == 0) {
    return Status::NotFound("no sweep " + std::to_string(id)).with_field("id");
  }
  return Status::Ok();
}

Result<std::vector<int64_t>> Store::delete_sweep(int64_t id) {
  std::lock_guard<std::mutex> lock(write_mu_);
  Transaction tx(writer_);
  if (!tx.status().ok()) return tx.status();
  {
    Stmt st(writer_, "SELECT COUNT(*) FROM sweeps WHERE id = ?");
    st.bind(1, id);
    if (st.step() != SQLITE_ROW) return st.error();
    if (st.i64(0) == 0) return Status::NotFound("no sweep " + std::to_string(id)).with_field("id");
  }
  std::vector<int64_t> jobs, busy;
  {
    Stmt st(writer_, "SELECT id, state FROM jobs WHERE sweep_id = ? ORDER BY id");
    st.bind(1, id);
    int rc;
    while ((rc = st.step()) == SQLITE_ROW) {
      jobs.push_back(st.i64(0));
      const std::string state = st.text(1);
      if (state == "queued" || state == "running") busy.push_back(st.i64(0));
    }
    if (rc != SQLITE_DONE) return st.error();
  }
  if (!busy.empty()) {
    std::string list;
    for (size_t i = 0; i < busy.size() && i < 5; ++i)
      list += (i ? ", " : "") + std::to_string(busy[i]);
    if (busy.size() > 5) list += ", …";
    return Status::FailedPrecondition("sweep " + std::to_string(id) + " has " +
                                      std::to_string(busy.size()) + " queued or running jobs (" +
                                      list + "): cancel them first")
        .with_field("id");
  }
  for (const char* sql :
       {"DELETE FROM epochs WHERE job_id IN (SELECT id FROM jobs WHERE sweep_id = ?1)",
        "DELETE FROM test_results WHERE job_id IN (SELECT id FROM jobs WHERE sweep_id = ?1)",
        "DELETE FROM latents WHERE job_id IN (SELECT id FROM jobs WHERE sweep_id = ?1)",
        "DELETE FROM separability WHERE job_id IN (SELECT id FROM jobs WHERE sweep_id = ?1)",
        "DELETE FROM worker_leases WHERE job_id IN (SELECT id FROM jobs WHERE sweep_id = ?1)",
        "DELETE FROM jobs WHERE sweep_id = ?1", "DELETE FROM idempotency_keys WHERE sweep_id = ?1",
        "DELETE FROM sweeps WHERE id = ?1"}) {
    Stmt st(writer_, sql);
    Status s = st.bind(1, id).run();
    if (!s.ok()) return s;
  }
  Status s = tx.commit();
  if (!s.ok()) return s;
  return jobs;
}

Result<std::vector<int64_t>> Store::sweep_job_ids(int64_t sweep_id) {
  auto r = reader();
  if (!r.ok()) return r.status();
  Stmt st((*r)->db(), "SELECT id FROM jobs WHERE sweep_id = ? ORDER BY id");
  if (!st.prepared()) return st.error();
  st.bind(1, sweep_id);
  std::vector<int64_t> out;
  int rc;
  while ((rc = st.step()) == SQLITE_ROW) out.push_back(st.i64(0));
  if (rc != SQLITE_DONE) return st.error();
  return out;
}

Result<std::vector<JobRecord>> Store::sweep_jobs(int64_t sweep_id) {
  auto r = reader();
  if (!r.ok()) return r.status();
  const std::string sql = std::string(kJobSelect) + " WHERE j.sweep_id = ? ORDER BY j.id";
  Stmt st((*r)->db(), sql.c_str());
  if (!st.prepared()) return st.error();
  st.bind(1, sweep_id);
  return job_rows(st);
}

Result<std::vector<JobEpochs>> Store::sweep_epochs(int64_t sweep_id) {
  auto r = reader();
  if (!r.ok()) return r.status();
  Stmt st((*r)->db(),
          "SELECT j.id, j.condition, e.epoch, e.loss, e.val_obs_mse, e.val_action_mse, "
          "e.val_policy_mse, e.seconds, e.val_open_loop FROM jobs j JOIN epochs e "
          "ON e.job_id = j.id WHERE j.sweep_id = ? ORDER BY j.id, e.epoch");
  if (!st.prepared()) return st.error();
  st.bind(1, sweep_id);
  std::vector<JobEpochs> out;
  int rc;
  while ((rc = st.step()) == SQLITE_ROW) {
    if (out.empty() || out.back().job_id != st.i64(0)) {
      out.push_back({st.i64(0), st.text(1), {}});
    }
    EpochRecord e;
    e.epoch = st.i32(2);
    e.loss = st.metric(3);
    e.val = split_metrics(st.metric(4), st.metric(5), st.metric(6));
    read_open_loop(st, 8, e.val);
    e.seconds = st.f64(7);
    out.back().epochs.push_back(e);
  }
  if (rc != SQLITE_DONE) return st.error();
  return out;
}

// --- jobs -------------------------------------------------------------------------------------

Result<JobRecord> Store::job(int64_t id) {
  auto r = reader();
  if (!r.ok()) return r.status();
  const std::string sql = std::string(kJobSelect) + " WHERE j.id = ?";
  Stmt st((*r)->db(), sql.c_str());
  if (!st.prepared()) return st.error();
  st.bind(1, id);
  const int rc = st.step();
  if (rc == SQLITE_DONE) return not_found("job", id);
  if (rc != SQLITE_ROW) return st.error();
  return job_row(st);
}

Result<Listing<JobRecord>> Store::jobs(const std::optional<int64_t>& sweep_id,
                                       const std::optional<JobState>& state, const Page& page) {
  auto r = reader();
  if (!r.ok()) return r.status();
  std::optional<std::string> state_text;
  if (state) state_text = to_string(*state);
  constexpr const char* kWhere =
      " WHERE (?1 IS NULL OR j.sweep_id = ?1) AND (?2 IS NULL OR j.state = ?2)";
  Listing<JobRecord> out;
  {
    const std::string sql = std::string("SELECT COUNT(*) FROM jobs j") + kWhere;
    Stmt st((*r)->db(), sql.c_str());
    if (!st.prepared()) return st.error();
    st.bind_optional(1, sweep_id).bind_optional(2, state_text);
    if (st.step() != SQLITE_ROW) return st.error();
    out.total = st.i64(0);
  }
  const std::string sql = std::string(kJobSelect) + kWhere + " ORDER BY j.id LIMIT ?3 OFFSET ?4";
  Stmt st((*r)->db(), sql.c_str());
  if (!st.prepared()) return st.error();
  st.bind_optional(1, sweep_id)
      .bind_optional(2, state_text)
      .bind(3, page.limit)
      .bind(4, page.offset);
  Result<std::vector<JobRecord>> rows = job_rows(st);
  if (!rows.ok()) return rows.status();
  out.items = std::move(*rows);
  return out;
}

Result<JobCounts> Store::job_counts() {
  auto r = reader();
  if (!r.ok()) return r.status();
  Stmt st((*r)->db(), "SELECT state, COUNT(*) FROM jobs GROUP BY state");
  if (!st.prepared()) return st.error();
  JobCounts c;
  int rc;
  while ((rc = st.step()) == SQLITE_ROW) {
    const std::optional<JobState> s = parse_job_state(st.text(0));
    const int64_t n = st.i64(1);
    if (!s) continue;
    switch (*s) {
      case JobState::kQueued:
        c.queued = n;
        break;
      case JobState::kRunning:
        c.running = n;
        break;
      case JobState::kSucceeded:
        c.succeeded = n;
        break;
      case JobState::kFailed:
        c.failed = n;
        break;
      case JobState::kCancelled:
        c.cancelled = n;
        break;
    }
  }
  if (rc != SQLITE_DONE) return st.error();
  return c;
}

// --- job lifecycle ----------------------------------------------------------------------------

Result<int64_t> Store::requeue_running() {
  std::lock_guard<std::mutex> lock(write_mu_);
  return run_counted(writer_, "UPDATE jobs SET state = 'queued' WHERE state = 'running'");
}

Result<std::optional<JobRecord>> Store::claim_next_job(double now) {
  int64_t id = 0;
  {
    std::lock_guard<std::mutex> lock(write_mu_);
    Transaction tx(writer_);
    if (!tx.status().ok()) return tx.status();
    Stmt next(writer_, "SELECT id FROM jobs WHERE state = 'queued' ORDER BY sweep_id, id LIMIT 1");
    const int rc = next.step();
    if (rc == SQLITE_DONE) return std::optional<JobRecord>();
    if (rc != SQLITE_ROW) return next.error();
    id = next.i64(0);
    Stmt claim(writer_,
               "UPDATE jobs SET state = 'running', attempts = attempts + 1, "
               "started_at = IFNULL(started_at, ?), finished_at = NULL WHERE id = ?");
    Status s = claim.bind(1, now).bind(2, id).run();
    if (!s.ok()) return s;
    s = tx.commit();
    if (!s.ok()) return s;
  }
  Result<JobRecord> j = job(id);
  if (!j.ok()) return j.status();
  return std::optional<JobRecord>(std::move(*j));
}

Status Store::update_progress(int64_t job_id, double progress) {
  std::lock_guard<std::mutex> lock(write_mu_);
  Stmt st(writer_, "UPDATE jobs SET progress = ? WHERE id = ? AND state = 'running'");
  return st.bind(1, progress).bind(2, job_id).run();
}

Status Store::record_epoch(int64_t job_id, const EpochRecord& record, double progress) {
  std::lock_guard<std::mutex> lock(write_mu_);
  Transaction tx(writer_);
  if (!tx.status().ok()) return tx.status();
  Status s = insert_epoch(writer_, job_id, record);
  if (!s.ok()) return s;
  Stmt st(writer_, "UPDATE jobs SET progress = ?, epoch = MAX(epoch, ?) WHERE id = ?");
  s = st.bind(1, progress).bind(2, record.epoch).bind(3, job_id).run();
  if (!s.ok()) return s;
  return tx.commit();
}

Status Store::record_epochs(int64_t job_id, const std::vector<EpochRecord>& records) {
  std::lock_guard<std::mutex> lock(write_mu_);
  Transaction tx(writer_);
  if (!tx.status().ok()) return tx.status();
  int last = 0;
  for (const EpochRecord& e : records) {
    Status s = insert_epoch(writer_, job_id, e);
    if (!s.ok()) return s;
    last = std::max(last, e.epoch);
  }
  Stmt st(writer_, "UPDATE jobs SET epoch = MAX(epoch, ?) WHERE id = ?");
  Status s = st.bind(1, last).bind(2, job_id).run();
  if (!s.ok()) return s;
  return tx.commit();
}

Status Store::finish_succeeded(int64_t job_id, const TrainOutcome& outcome,
                               const LatentSeparability& separability, const std::string& etag,
                               double now) {
  std::lock_guard<std::mutex> lock(write_mu_);
  Transaction tx(writer_);
  if (!tx.status().ok()) return tx.status();
  int last_epoch = 0;
  for (const EpochRecord& e : outcome.epochs) {
    Status s = insert_epoch(writer_, job_id, e);
    if (!s.ok()) return s;
    last_epoch = std::max(last_epoch, e.epoch);
  }
  {
    Stmt st(writer_,
            "INSERT OR REPLACE INTO test_results(job_id, obs_mse, action_mse, policy_mse, "
            "open_loop) VALUES (?, ?, ?, ?, ?)");
    Status s = st.bind(1, job_id)
                   .bind(2, outcome.test.obs_mse)
                   .bind(3, outcome.test.action_mse)
                   .bind(4, outcome.test.policy_mse)
                   .bind(5, open_loop_text(outcome.test))
                   .run();
    if (!s.ok()) return s;
  }
  for (const LatentTrajectory& l : outcome.latents) {
    Stmt st(writer_,
            "INSERT OR REPLACE INTO latents(job_id, trajectory, split, labels, steps, state_dim, "
            "states) VALUES (?, ?, ?, ?, ?, ?, ?)");
    const json labels = l.labels;
    Status s = st.bind(1, job_id)
                   .bind(2, l.trajectory)
                   .bind(3, l.split)
                   .bind(4, labels.dump())
                   .bind(5, static_cast<int64_t>(l.states.rows()))
                   .bind(6, static_cast<int64_t>(l.states.cols()))
                   .bind_blob(7, l.states.data(), sizeof(float) * l.states.size())
                   .run();
    if (!s.ok()) return s;
  }
  Status sep = insert_separability(writer_, job_id, separability);
  if (!sep.ok()) return sep;
  Stmt st(writer_,
          "UPDATE jobs SET state = 'succeeded', progress = 1, epoch = ?, error = NULL, "
          "finished_at = ?, checkpoint_etag = ? WHERE id = ? AND state = 'running'");
  st.bind(1, last_epoch).bind(2, now).bind(3, etag).bind(4, job_id);
  Result<bool> changed = update_changed(writer_, st);
  if (!changed.ok()) return changed.status();
  if (!*changed) {
    return Status::FailedPrecondition("job " + std::to_string(job_id) + " is no longer running")
        .with_field("id");
  }
  return tx.commit();
}

Status Store::finish_failed(int64_t job_id, const std::string& error, double now) {
  std::lock_guard<std::mutex> lock(write_mu_);
  Stmt st(writer_,
          "UPDATE jobs SET state = 'failed', error = ?, finished_at = ? "
          "WHERE id = ? AND state IN ('queued', 'running')");
  return st.bind(1, error).bind(2, now).bind(3, job_id).run();
}

Status Store::finish_cancelled(int64_t job_id, double now) {
  std::lock_guard<std::mutex> lock(write_mu_);
  Stmt st(writer_, "UPDATE jobs SET state = 'cancelled', finished_at = ? WHERE id = ?");
  return st.bind(1, now).bind(2, job_id).run();
}

Status Store::requeue(int64_t job_id) {
  std::lock_guard<std::mutex> lock(write_mu_);
  Stmt st(writer_, "UPDATE jobs SET state = 'queued' WHERE id = ? AND state = 'running'");
  return st.bind(1, job_id).run();
}

Result<bool> Store::cancel_if_queued(int64_t job_id, double now) {
  std::lock_guard<std::mutex> lock(write_mu_);
  Stmt st(writer_,
          "UPDATE jobs SET state = 'cancelled', finished_at = ? WHERE id = ? AND state = 'queued'");
  st.bind(1, now).bind(2, job_id);
  return update_changed(writer_, st);
}

Status Store::restart_job(int64_t job_id) {
  std::lock_guard<std::mutex> lock(write_mu_);
  Transaction tx(writer_);
  if (!tx.status().ok()) return tx.status();
  Stmt st(writer_, "UPDATE jobs SET progress = 0, epoch = 0 WHERE id = ? AND state = 'running'");
  Status s = st.bind(1, job_id).run();
  if (s.ok()) s = delete_results(writer_, job_id);
  if (!s.ok()) return s;
  return tx.commit();
}

Result<bool> Store::reset_for_retry(int64_t job_id) {
  std::lock_guard<std::mutex> lock(write_mu_);
  Transaction tx(writer_);
  if (!tx.status().ok()) return tx.status();
  Stmt st(writer_,
          "UPDATE jobs SET state = 'queued', progress = 0, epoch = 0, error = NULL, "
          "started_at = NULL, finished_at = NULL, checkpoint_etag = NULL "
          "WHERE id = ? AND state IN ('failed', 'cancelled')");
  st.bind(1, job_id);
  Result<bool> changed = update_changed(writer_, st);
  if (!changed.ok() || !*changed) return changed;
  Status s = delete_results(writer_, job_id);
  if (!s.ok()) return s;
  // A job queued again from scratch gets a new lease when a scheduler takes it.
  Stmt lease(writer_, "DELETE FROM worker_leases WHERE job_id = ?");
  s = lease.bind(1, job_id).run();
  if (!s.ok()) return s;
  s = tx.commit();
  if (!s.ok()) return s;
  return true;
}

// --- worker leases ----------------------------------------------------------------------------

Result<std::vector<JobRecord>> Store::unleased_queued_jobs(int64_t limit) {
  auto r = reader();
  if (!r.ok()) return r.status();
  const std::string sql = std::string(kJobSelect) +
                          " WHERE j.state = 'queued' AND j.id NOT IN (SELECT job_id FROM "
                          "worker_leases) ORDER BY j.sweep_id, j.id LIMIT ?";
  Stmt st((*r)->db(), sql.c_str());
  if (!st.prepared()) return st.error();
  st.bind(1, limit);
  return job_rows(st);
}

Status Store::put_lease(const WorkerLease& lease) {
  std::lock_guard<std::mutex> lock(write_mu_);
  Stmt st(writer_,
          "INSERT OR REPLACE INTO worker_leases(job_id, token, scheduler_id, submitted_at) "
          "VALUES (?, ?, ?, ?)");
  return st.bind(1, lease.job_id)
      .bind(2, lease.token)
      .bind(3, lease.scheduler_id)
      .bind(4, lease.submitted_at)
      .run();
}

namespace {

constexpr const char* kLeaseColumns = "l.job_id, l.token, l.scheduler_id, l.submitted_at";

WorkerLease lease_row(const Stmt& st) {
  return {st.i64(0), st.text(1), st.text(2), st.f64(3)};
}

}  // namespace

Result<std::optional<WorkerLease>> Store::lease(int64_t job_id) {
  auto r = reader();
  if (!r.ok()) return r.status();
  const std::string sql =
      std::string("SELECT ") + kLeaseColumns + " FROM worker_leases l WHERE l.job_id = ?";
  Stmt st((*r)->db(), sql.c_str());
  if (!st.prepared()) return st.error();
  st.bind(1, job_id);
  const int rc = st.step();
  if (rc == SQLITE_DONE) return std::optional<WorkerLease>();
  if (rc != SQLITE_ROW) return st.error();
  return std::optional<WorkerLease>(lease_row(st));
}

Result<std::vector<WorkerLease>> Store::active_leases() {
  auto r = reader();
  if (!r.ok()) return r.status();
  const std::string sql = std::string("SELECT ") + kLeaseColumns +
                          " FROM worker_leases l JOIN jobs j ON j.id = l.job_id "
                          "WHERE j.state IN ('queued', 'running') ORDER BY l.job_id";
  Stmt st((*r)->db(), sql.c_str());
  if (!st.prepared()) return st.error();
  std::vector<WorkerLease> out;
  int rc;
  while ((rc = st.step()) == SQLITE_ROW) out.push_back(lease_row(st));
  if (rc != SQLITE_DONE) return st.error();
  return out;
}

Result<JobRecord> Store::start_leased_job(int64_t job_id, double now) {
  {
    std::lock_guard<std::mutex> lock(write_mu_);
    Stmt st(writer_,
            "UPDATE jobs SET state = 'running', attempts = attempts + 1, "
            "started_at = IFNULL(started_at, ?), finished_at = NULL "
            "WHERE id = ? AND state = 'queued'");
    Status s = st.bind(1, now).bind(2, job_id).run();
    if (!s.ok()) return s;
  }
  Result<JobRecord> job = this->job(job_id);
  if (!job.ok()) return job;
  if (is_final(job->state)) {
    return Status::FailedPrecondition("job " + std::to_string(job_id) + " has already ended (" +
                                      to_string(job->state) + ")")
        .with_field("id");
  }
  return job;
}

Status Store::drop_lease(int64_t job_id, bool requeue) {
  std::lock_guard<std::mutex> lock(write_mu_);
  Transaction tx(writer_);
  if (!tx.status().ok()) return tx.status();
  Stmt del(writer_, "DELETE FROM worker_leases WHERE job_id = ?");
  Status s = del.bind(1, job_id).run();
  if (!s.ok()) return s;
  if (requeue) {
    Stmt st(writer_, "UPDATE jobs SET state = 'queued' WHERE id = ? AND state = 'running'");
    s = st.bind(1, job_id).run();
    if (!s.ok()) return s;
  }
  return tx.commit();
}

Result<bool> Store::cancel_leased(int64_t job_id, double now) {
  std::lock_guard<std::mutex> lock(write_mu_);
  Transaction tx(writer_);
  if (!tx.status().ok()) return tx.status();
  Stmt st(writer_,
          "UPDATE jobs SET state = 'cancelled', finished_at = ? "
          "WHERE id = ? AND state IN ('queued', 'running')");
  st.bind(1, now).bind(2, job_id);
  Result<bool> changed = update_changed(writer_, st);
  if (!changed.ok() || !*changed) return changed;
  Stmt del(writer_, "DELETE FROM worker_leases WHERE job_id = ?");
  Status s = del.bind(1, job_id).run();
  if (!s.ok()) return s;
  s = tx.commit();
  if (!s.ok()) return s;
  return true;
}

Result<int64_t> Store::requeue_unleased_running() {
  std::lock_guard<std::mutex> lock(write_mu_);
  return run_counted(writer_,
                     "UPDATE jobs SET state = 'queued' WHERE state = 'running' AND id NOT IN "
                     "(SELECT job_id FROM worker_leases)");
}

Result<int64_t> Store::drop_active_leases() {
  std::lock_guard<std::mutex> lock(write_mu_);
  return run_counted(writer_,
                     "DELETE FROM worker_leases WHERE job_id IN "
                     "(SELECT id FROM jobs WHERE state IN ('queued', 'running'))");
}

// --- results ----------------------------------------------------------------------------------

Result<std::vector<EpochRecord>> Store::epochs(int64_t job_id) {
  auto r = reader();
  if (!r.ok()) return r.status();
  Stmt st((*r)->db(),
          "SELECT epoch, loss, val_obs_mse, val_action_mse, val_policy_mse, seconds, "
          "val_open_loop FROM epochs WHERE job_id = ? ORDER BY epoch");
  if (!st.prepared()) return st.error();
  st.bind(1, job_id);
  std::vector<EpochRecord> out;
  int rc;
  while ((rc = st.step()) == SQLITE_ROW) {
    EpochRecord e;
    e.epoch = st.i32(0);
    e.loss = st.metric(1);
    e.val = split_metrics(st.metric(2), st.metric(3), st.metric(4));
    read_open_loop(st, 6, e.val);
    e.seconds = st.f64(5);
    out.push_back(e);
  }
  if (rc != SQLITE_DONE) return st.error();
  return out;
}

Result<std::vector<LatentTrajectory>> Store::latents(int64_t job_id,
                                                     const std::optional<std::string>& split) {
  auto r = reader();
  if (!r.ok()) return r.status();
  Stmt st((*r)->db(),
          "SELECT trajectory, split, labels, steps, state_dim, states FROM latents "
          "WHERE job_id = ?1 AND (?2 IS NULL OR split = ?2) ORDER BY trajectory");
  if (!st.prepared()) return st.error();
  st.bind(1, job_id).bind_optional(2, split);
  std::vector<LatentTrajectory> out;
  int rc;
  while ((rc = st.step()) == SQLITE_ROW) {
    LatentTrajectory l;
    l.trajectory = st.i32(0);
    l.split = st.text(1);
    Result<json> labels = parse_json(st.text(2));
    if (!labels.ok()) return labels.status();
    for (auto it = labels->begin(); it != labels->end(); ++it) {
      if (it.value().is_string()) l.labels[it.key()] = it.value().get<std::string>();
    }
    const int64_t steps = st.i64(3);
    const int64_t dim = st.i64(4);
    const std::string bytes = st.blob(5);
    if (static_cast<int64_t>(bytes.size()) != steps * dim * static_cast<int64_t>(sizeof(float))) {
      return Status::Internal("database: latent of job " + std::to_string(job_id) +
                              " has the wrong size");
    }
    l.states.resize(steps, dim);
    if (!bytes.empty()) std::memcpy(l.states.data(), bytes.data(), bytes.size());
    out.push_back(std::move(l));
  }
  if (rc != SQLITE_DONE) return st.error();
  return out;
}

Status Store::record_separability(int64_t job_id, const LatentSeparability& separability) {
  std::lock_guard<std::mutex> lock(write_mu_);
  return insert_separability(writer_, job_id, separability);
}

Result<std::map<int64_t, LatentSeparability>> Store::sweep_separability(int64_t sweep_id) {
  auto r = reader();
  if (!r.ok()) return r.status();
  Stmt st((*r)->db(),
          "SELECT s.job_id, s.silhouette, s.knn FROM separability s JOIN jobs j ON j.id = s.job_id "
          "WHERE j.sweep_id = ? ORDER BY s.job_id");
  if (!st.prepared()) return st.error();
  st.bind(1, sweep_id);
  std::map<int64_t, LatentSeparability> out;
  int rc;
  while ((rc = st.step()) == SQLITE_ROW) {
    LatentSeparability s;
    s.silhouette = st.opt_f64(1);
    Result<json> knn = parse_json(st.text(2));
    if (!knn.ok()) return knn.status();
    s.knn = knn_from_json(*knn, &s.current);
    out[st.i64(0)] = std::move(s);
  }
  if (rc != SQLITE_DONE) return st.error();
  return out;
}

}  // namespace phri::server
