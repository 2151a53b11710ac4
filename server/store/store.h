// The experiment store (README.md#api-apiv1): datasets, sweeps, jobs, per-epoch metrics, test
// results and latent trajectories in one SQLite file in WAL mode. The only place in phri with SQL.
//
// Thread-safe: writes go through one connection under a mutex, reads use a pool of their own
// connections, so reads never wait for training to write. Every method returns a value or the
// Status saying why not; NotFound names the field "id".
//
// One file per table: store/datasets.cc, sweeps.cc, jobs.cc (with the job lifecycle),
// leases.cc, results.cc and provenance.cc; store/store.cc opens the database and keeps the
// connections.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "phri/status.h"
#include "phri/trainer.h"
#include "store/migrations.h"
#include "store/records.h"

namespace phri::server {

class Store {
 public:
  // Opens or creates the database file, switches it to WAL and applies the migrations.
  // FailedPrecondition, naming the file and leaving its bytes as they were, when it is not an
  // SQLite database, is truncated or damaged (PRAGMA quick_check), or is read-only.
  static Result<std::unique_ptr<Store>> open(const std::string& path,
                                             const std::vector<Migration>& migrations);
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  // The schema versions recorded in the database, ascending.
  Result<std::vector<int>> schema_versions();

  // --- datasets -------------------------------------------------------------------------------
  // Inserts the record (its id is ignored) and, inside the same transaction, calls place(id) so
  // that the dataset's files are in place before the row is committed; an error from place
  // rolls the row back. Returns the new id.
  // With a key, the key is recorded in the same transaction; FailedPrecondition (field
  // "Idempotency-Key") when it was recorded meanwhile, by a request at the same time.
  Result<int64_t> insert_dataset(const DatasetRecord& record,
                                 const std::function<Status(int64_t)>& place,
                                 const IdempotencyKey& key = {});
  // The dataset a POST /datasets with this key made: nullopt when the key is new, the id when
  // it was used with the same request_hash, FailedPrecondition (field "Idempotency-Key") when
  // with another.
  Result<std::optional<int64_t>> dataset_for_key(const IdempotencyKey& key);
  Result<DatasetRecord> dataset(int64_t id);
  Result<Listing<DatasetRecord>> datasets(const Page& page);
  // Removes the dataset's row and its idempotency keys in one transaction (its folder is the
  // caller's to remove, after this commit). FailedPrecondition naming the sweeps while any
  // sweep uses it; NotFound when unknown.
  Status delete_dataset(int64_t id);

  // --- sweeps ---------------------------------------------------------------------------------
  // Creates the sweep and one queued job per condition × grid point × seed (conditions outer,
  // seeds inner), each job with its point, atomically.
  // With an idempotency key seen before: the same sweep (replayed) when request_hash matches,
  // FailedPrecondition (field "Idempotency-Key") when it does not. NotFound (field
  // "dataset_id") for an unknown dataset.
  Result<CreatedSweep> create_sweep(const NewSweep& sweep);
  Result<SweepRecord> sweep(int64_t id);
  // Sweeps by id (descending: newest first), optionally only those in one state or with one
  // tag.
  Result<Listing<SweepRecord>> sweeps(const std::optional<std::string>& state, const Page& page,
                                      const std::optional<std::string>& tag = std::nullopt,
                                      bool descending = false);
  // Sets the fields given. NotFound for an unknown sweep.
  Status update_sweep(int64_t id, const std::optional<std::string>& name,
                      const std::optional<std::string>& notes,
                      const std::optional<std::vector<std::string>>& tags);
  // Removes the sweep, its jobs and everything recorded about them in one transaction and
  // returns the removed job ids (their folders are the caller's to remove, after this commit).
  // FailedPrecondition naming the jobs while any is queued or running; NotFound when unknown.
  Result<std::vector<int64_t>> delete_sweep(int64_t id);
  // The sweep's job ids in creation order.
  Result<std::vector<int64_t>> sweep_job_ids(int64_t sweep_id);
  // The sweep's jobs with their test results.
  Result<std::vector<JobRecord>> sweep_jobs(int64_t sweep_id);
  // Per-epoch records of every job of the sweep.
  Result<std::vector<JobEpochs>> sweep_epochs(int64_t sweep_id);

  // --- jobs -----------------------------------------------------------------------------------
  Result<JobRecord> job(int64_t id);
  // Jobs by id (descending: newest first), optionally of one sweep, in one state or with one
  // tag.
  Result<Listing<JobRecord>> jobs(const std::optional<int64_t>& sweep_id,
                                  const std::optional<JobState>& state, const Page& page,
                                  const std::optional<std::string>& tag = std::nullopt,
                                  bool descending = false);
  // Sets the fields given. NotFound for an unknown job.
  Status update_job(int64_t id, const std::optional<std::string>& name,
                    const std::optional<std::string>& notes,
                    const std::optional<std::vector<std::string>>& tags);
  // Counts over every job.
  Result<JobCounts> job_counts();

  // --- job lifecycle (the executor's) ---------------------------------------------------------
  // Every running job back to queued (at start, after a crash). Returns how many.
  Result<int64_t> requeue_running();
  // The first queued job by (sweep id, job id), now running with one more attempt; nullopt
  // when none is queued.
  Result<std::optional<JobRecord>> claim_next_job(double now);
  // Progress of a running job (ignored when the job is no longer running).
  Status update_progress(int64_t job_id, double progress);
  // Stores one epoch's record (replacing a record of the same epoch) and the job's progress.
  Status record_epoch(int64_t job_id, const EpochRecord& record, double progress);
  // Stores epoch records (each replacing a record of the same epoch), in one transaction.
  Status record_epochs(int64_t job_id, const std::vector<EpochRecord>& records);
  // Running → succeeded with every epoch record, the test metrics, the latents, their
  // separability and the checkpoint's ETag, in one transaction. FailedPrecondition (nothing
  // changed) when the job is no longer running.
  Status finish_succeeded(int64_t job_id, const TrainOutcome& outcome,
                          const LatentSeparability& separability, const std::string& etag,
                          double now);
  // Queued or running → failed with the reason (a final job stays as it is).
  Status finish_failed(int64_t job_id, const std::string& error, double now);
  // Running → cancelled.
  Status finish_cancelled(int64_t job_id, double now);
  // A running job starts over from epoch 0 (its resume state was unusable): its epoch records
  // are dropped and its progress reset.
  Status restart_job(int64_t job_id);
  // Running → queued (stopped by a shutdown; it resumes from its last epoch).
  Status requeue(int64_t job_id);
  // Queued → cancelled. False when the job was not queued.
  Result<bool> cancel_if_queued(int64_t job_id, double now);
  // Failed or cancelled → queued, dropping its epochs, test results, latents, separability and
  // worker lease.
  // False when the job is in another state.
  Result<bool> reset_for_retry(int64_t job_id);

  // --- worker leases (the Slurm executor's) --------------------------------------------------
  // Queued jobs without a lease by (sweep id, job id), at most limit.
  Result<std::vector<JobRecord>> unleased_queued_jobs(int64_t limit);
  // Adds or replaces the job's lease.
  Status put_lease(const WorkerLease& lease);
  // The job's lease; nullopt when it has none.
  Result<std::optional<WorkerLease>> lease(int64_t job_id);
  // The leases of jobs that are queued or running.
  Result<std::vector<WorkerLease>> active_leases();
  // The worker of a leased job begins: queued → running with one more attempt. A running job
  // stays as it is (a worker's repeated start). FailedPrecondition for a final job.
  Result<JobRecord> start_leased_job(int64_t job_id, double now);
  // Drops the job's lease and, when requeue is set, puts a running job back in the queue (it
  // resumes from its last stored epoch), in one transaction.
  Status drop_lease(int64_t job_id, bool requeue);
  // Queued or running → cancelled, dropping its lease, in one transaction. False when the job
  // had already ended.
  Result<bool> cancel_leased(int64_t job_id, double now);
  // Running jobs without a lease back to queued (at start of the Slurm executor). Returns how
  // many.
  Result<int64_t> requeue_unleased_running();
  // Drops the leases of every job that is not final (at start of the local executor, which
  // then owns them all). Returns how many.
  Result<int64_t> drop_active_leases();

  // --- results --------------------------------------------------------------------------------
  Result<std::vector<EpochRecord>> epochs(int64_t job_id);
  // Latent trajectories of a job, by trajectory index; split filters when set.
  Result<std::vector<LatentTrajectory>> latents(int64_t job_id,
                                                const std::optional<std::string>& split);
  // Stores (replacing) a job's separability.
  Status record_separability(int64_t job_id, const LatentSeparability& separability);
  // The separability of the sweep's jobs that have one, by job id.
  Result<std::map<int64_t, LatentSeparability>> sweep_separability(int64_t sweep_id);
  // Stores (replacing) a job's provenance; it is read back with the job (JobRecord::provenance)
  // and dropped with its results. NotFound for an unknown job.
  Status record_provenance(int64_t job_id, const JobProvenance& provenance);

 private:
  // A read connection from the pool, given back to it when the Reader goes.
  class Reader {
   public:
    Reader(Store* store, sqlite3* db) : store_(store), db_(db) {}
    ~Reader() { store_->give_back(db_); }
    Reader(const Reader&) = delete;
    Reader& operator=(const Reader&) = delete;
    sqlite3* db() const { return db_; }

   private:
    Store* store_;
    sqlite3* db_;
  };

  explicit Store(sqlite3* writer, std::string path);
  // A read connection from the pool (opened on demand).
  Result<std::unique_ptr<Reader>> reader();
  void give_back(sqlite3* db);

  const std::string path_;
  std::mutex write_mu_;
  sqlite3* writer_;
  std::mutex pool_mu_;
  std::vector<sqlite3*> pool_;
};

}  // namespace phri::server
