// Store: the jobs table, read and moved through its states.
#include "store/store.h"

#include <algorithm>

#include "store/rows.h"
#include "store/sqlite.h"

namespace phri::server {

using nlohmann::json;
using sql::delete_results;
using sql::insert_epoch;
using sql::insert_separability;
using sql::job_row;
using sql::job_rows;
using sql::kJobSelect;
using sql::not_found;
using sql::open_loop_text;
using sql::run_counted;
using sql::Stmt;
using sql::Transaction;
using sql::update_changed;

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
                                       const std::optional<JobState>& state, const Page& page,
                                       const std::optional<std::string>& tag, bool descending) {
  auto r = reader();
  if (!r.ok()) return r.status();
  std::optional<std::string> state_text;
  if (state) state_text = to_string(*state);
  constexpr const char* kWhere =
      " WHERE (?1 IS NULL OR j.sweep_id = ?1) AND (?2 IS NULL OR j.state = ?2) AND (?5 IS NULL OR "
      "EXISTS (SELECT 1 FROM json_each(j.tags) WHERE value = ?5))";
  Listing<JobRecord> out;
  {
    const std::string sql = std::string("SELECT COUNT(*) FROM jobs j") + kWhere;
    Stmt st((*r)->db(), sql.c_str());
    if (!st.prepared()) return st.error();
    st.bind_optional(1, sweep_id).bind_optional(2, state_text).bind_optional(5, tag);
    if (st.step() != SQLITE_ROW) return st.error();
    out.total = st.i64(0);
  }
  const std::string sql = std::string(kJobSelect) + kWhere +
                          (descending ? " ORDER BY j.id DESC" : " ORDER BY j.id") +
                          " LIMIT ?3 OFFSET ?4";
  Stmt st((*r)->db(), sql.c_str());
  if (!st.prepared()) return st.error();
  st.bind_optional(1, sweep_id)
      .bind_optional(2, state_text)
      .bind(3, page.limit)
      .bind(4, page.offset)
      .bind_optional(5, tag);
  Result<std::vector<JobRecord>> rows = job_rows(st);
  if (!rows.ok()) return rows.status();
  out.items = std::move(*rows);
  return out;
}

Status Store::update_job(int64_t id, const std::optional<std::string>& name,
                         const std::optional<std::string>& notes,
                         const std::optional<std::vector<std::string>>& tags) {
  std::lock_guard<std::mutex> lock(write_mu_);
  return sql::update_annotation(writer_, "jobs", "job", id, name, notes, tags);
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
            "open_loop, best_epoch, best_obs_mse, best_action_mse, best_policy_mse, "
            "best_open_loop) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
    // A best epoch of 0 (a result without one): the best columns stay NULL.
    if (outcome.best_epoch > 0) {
      st.bind(6, outcome.best_epoch)
          .bind(7, outcome.best_test.obs_mse)
          .bind(8, outcome.best_test.action_mse)
          .bind(9, outcome.best_test.policy_mse)
          .bind(10, open_loop_text(outcome.best_test));
    }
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

}  // namespace phri::server
