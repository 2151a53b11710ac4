// Store: the job_provenance table, written when a job succeeds or fails (read with the job:
// store/rows.cc).
#include "store/store.h"

#include "store/sqlite.h"

namespace phri::server {

using sql::not_found;
using sql::Stmt;

Status Store::record_provenance(int64_t job_id, const JobProvenance& p) {
  std::lock_guard<std::mutex> lock(write_mu_);
  Stmt st(
      writer_,
      "INSERT OR REPLACE INTO job_provenance(job_id, version, git_commit, executor, host, "
      "threads, cpu_seconds, peak_rss_mb, train_wall_seconds) "
      "SELECT ?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9 WHERE EXISTS (SELECT 1 FROM jobs WHERE id = ?1)");
  st.bind(1, job_id)
      .bind(2, p.version)
      .bind(3, p.commit)
      .bind(4, p.executor)
      .bind(5, p.host)
      .bind(6, p.threads)
      .bind(7, p.cpu_seconds)
      .bind(8, p.peak_rss_mb)
      .bind(9, p.train_wall_seconds);
  Result<bool> changed = sql::update_changed(writer_, st);
  if (!changed.ok()) return changed.status();
  return *changed ? Status::Ok() : not_found("job", job_id);
}

}  // namespace phri::server
