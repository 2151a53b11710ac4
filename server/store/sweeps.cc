// Store: the sweeps table, creating a sweep's jobs, and what is read per sweep.
#include "store/store.h"

#include "store/rows.h"
#include "store/sqlite.h"

namespace phri::server {

using nlohmann::json;
using sql::job_rows;
using sql::kJobSelect;
using sql::not_found;
using sql::parse_json;
using sql::read_open_loop;
using sql::split_metrics;
using sql::Stmt;
using sql::Transaction;

namespace {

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
    w.created_at, w.notes, w.tags, w.grid, IFNULL(c.q, 0) AS q, IFNULL(c.r, 0) AS r, IFNULL(c.s, 0) AS s,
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
  Result<json> grid = parse_json(st.text(21));
  if (grid.ok() && grid->is_object()) w.grid = *grid;
  return w;
}

constexpr const char* kSweepColumns =
    "id, name, dataset_id, preset, config, overrides, conditions, seeds, created_at, q, r, s, f, "
    "x, done, trained, first_start, last_end, state, notes, tags, grid";

}  // namespace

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
              "created_at, grid) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)");
      st.bind(1, n.name)
          .bind(2, n.dataset_id)
          .bind(3, n.preset)
          .bind(4, n.config.dump())
          .bind(5, n.overrides.dump())
          .bind(6, conditions.dump())
          .bind(7, seeds.dump())
          .bind(8, n.created_at)
          .bind(9, n.grid.dump());
      Status s = st.run();
      if (!s.ok()) return s;
      sweep_id = sqlite3_last_insert_rowid(writer_);
      const double now = n.created_at;
      for (const std::string& condition : n.conditions) {
        for (const json& point : n.points) {
          for (uint64_t seed : n.seeds) {
            Stmt job(writer_,
                     "INSERT INTO jobs(sweep_id, condition, seed, state, created_at, grid) "
                     "VALUES (?, ?, ?, 'queued', ?, ?)");
            s = job.bind(1, sweep_id)
                    .bind(2, condition)
                    .bind(3, static_cast<int64_t>(seed))
                    .bind(4, now)
                    .bind(5, point.dump())
                    .run();
            if (!s.ok()) return s;
          }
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
  return sql::update_annotation(writer_, "sweeps", "sweep", id, name, notes, tags);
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
          "e.val_policy_mse, e.seconds, e.val_open_loop, j.grid FROM jobs j JOIN epochs e "
          "ON e.job_id = j.id WHERE j.sweep_id = ? ORDER BY j.id, e.epoch");
  if (!st.prepared()) return st.error();
  st.bind(1, sweep_id);
  std::vector<JobEpochs> out;
  int rc;
  while ((rc = st.step()) == SQLITE_ROW) {
    if (out.empty() || out.back().job_id != st.i64(0)) {
      Result<json> grid = parse_json(st.text(9));
      out.push_back(
          {st.i64(0), st.text(1), grid.ok() && grid->is_object() ? *grid : json::object(), {}});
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

}  // namespace phri::server
