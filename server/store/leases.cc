// Store: the worker_leases table (the Slurm executor's).
#include "store/store.h"

#include "store/rows.h"
#include "store/sqlite.h"

namespace phri::server {

using sql::job_rows;
using sql::kJobSelect;
using sql::run_counted;
using sql::Stmt;
using sql::Transaction;
using sql::update_changed;

namespace {

constexpr const char* kLeaseColumns = "l.job_id, l.token, l.scheduler_id, l.submitted_at";

WorkerLease lease_row(const Stmt& st) {
  return {st.i64(0), st.text(1), st.text(2), st.f64(3)};
}

}  // namespace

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

}  // namespace phri::server
