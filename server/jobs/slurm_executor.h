// The Slurm executor (docs/cluster.md): every queued job becomes one Slurm job
// (sbatch) that runs `phri worker` on a compute node; the worker fetches the job and its dataset
// over the API, trains, and reports every epoch, its resume state and the result back
// (api/worker.cc). Each submission carries a fresh secret (a worker lease) that the worker's
// requests must present.
//
// Every poll the executor reconciles with the scheduler: a Slurm job that left squeue while its
// phri job was not final died (node failure, time limit, scancel by hand) — its phri job goes
// back to the queue and a new submission resumes it from its last reported epoch. After
// max_losses such losses the job fails, naming the Slurm job and its log. A phri cancel maps to
// scancel. Slurm jobs keep running while the server restarts; their workers retry.
// Thread-safe.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "jobs/job_executor.h"
#include "store/store.h"

namespace phri::server {

struct SlurmOptions {
  std::string data_dir;           // the data folder (job folders hold scripts and logs)
  std::string server_url;         // how workers reach this server, e.g. http://head:8080
  std::string worker_binary;      // the phri binary the workers run
  std::string partition;          // empty: the cluster's default
  std::vector<std::string> args;  // more sbatch arguments, after phri's own
  std::string bin_dir;            // where sbatch, squeue, scancel, sacct are; empty: PATH
  int max_submitted = 100;        // phri jobs handed to Slurm at once
  int poll_seconds = 10;          // between reconciliations
  int max_losses = 3;             // Slurm jobs lost before the phri job fails
  int worker_threads = 1;         // --cpus-per-task and the worker's threads
};

class SlurmExecutor final : public JobExecutor {
 public:
  SlurmExecutor(Store& store, SlurmOptions options);
  ~SlurmExecutor() override;
  SlurmExecutor(const SlurmExecutor&) = delete;
  SlurmExecutor& operator=(const SlurmExecutor&) = delete;

  // Running jobs without a lease (left by a local executor) go back to the queue; leased ones
  // are reconciled at the first poll.
  Status start() override;
  void notify() override;
  // Queued or running: cancelled at once, and its Slurm job scancel'ed.
  Result<JobState> cancel(int64_t job_id) override;
  Status retry(int64_t job_id) override;
  // Stops submitting and reconciling; Slurm jobs go on and report when the server is back.
  void shutdown() override;

  int slots() const override { return options_.max_submitted; }
  int busy_slots() const override;
  const char* kind() const override { return "slurm"; }

 private:
  void loop();
  // Hands queued jobs to Slurm while fewer than max_submitted are out.
  void submit();
  // Requeues (or fails) jobs whose Slurm job has gone without a final report.
  void reconcile();
  Status submit_one(const JobRecord& job);
  // A lost job: back to the queue, or failed after max_losses.
  void lost(const WorkerLease& lease);
  std::string tool(const std::string& name) const;
  // Logs a scheduler problem once until it changes.
  void complain(const std::string& message);

  Store& store_;
  const SlurmOptions options_;

  std::mutex mu_;  // the flags below and losses_; never held while a Slurm command runs
  std::condition_variable cv_;
  bool started_ = false;
  bool stopping_ = false;
  bool wake_ = false;
  std::map<int64_t, int> losses_;  // by phri job id
  std::mutex log_mu_;
  std::string last_complaint_;
  std::thread thread_;
};

}  // namespace phri::server
