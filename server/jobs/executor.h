// The local job executor (docs/api.md): N slots of a TBB arena train queued jobs
// concurrently, first in, first out by sweep then job. Progress and every epoch's metrics reach the
// store as they come. Each job keeps a folder <data>/jobs/<id>/ with its resume state and its
// checkpoint, so that a job stopped by a crash or a shutdown resumes from its last finished epoch
// and ends with the same numbers as an uninterrupted run. Training threads run at a lower CPU
// priority than the HTTP threads, so reads stay fast while every slot trains. Thread-safe: every
// public method may be called from any thread.
#pragma once

#include <tbb/global_control.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "data/dataset_library.h"
#include "jobs/job_executor.h"
#include "store/store.h"
#include "telemetry/telemetry.h"

namespace phri::server {

class Executor final : public JobExecutor {
 public:
  struct Options {
    int slots = 1;         // jobs trained at once
    std::string data_dir;  // the data folder
  };

  Executor(Store& store, DatasetLibrary& datasets, Telemetry& telemetry, Options options);
  // Shuts down (see shutdown) when still running.
  ~Executor();
  Executor(const Executor&) = delete;
  Executor& operator=(const Executor&) = delete;

  // Puts the jobs a previous process left running back in the queue (taking back any handed
  // to a cluster scheduler) and starts dispatching.
  Status start() override;
  void notify() override;
  // A running job is asked to stop; it is cancelled within a second.
  Result<JobState> cancel(int64_t job_id) override;
  Status retry(int64_t job_id) override;
  // Interrupts the running jobs, which go back to the queue to resume at the next start.
  void shutdown() override;

  int slots() const override { return options_.slots; }
  int busy_slots() const override;
  const char* kind() const override { return "local"; }

 private:
  struct Running {
    std::atomic<bool> cancel{false};
    bool requeue = false;  // stopped by a shutdown, not by the user
  };

  void dispatch_loop();
  void run(const JobRecord& job, const std::shared_ptr<Running>& running);
  // The final state of a job that has stopped; returns it to the store and frees its slot.
  void settle(int64_t job_id, const Result<TrainOutcome>& outcome, const Running& running);

  Store& store_;
  DatasetLibrary& datasets_;
  Telemetry& telemetry_;
  const Options options_;

  mutable std::mutex mu_;
  std::condition_variable cv_;
  bool started_ = false;
  bool stopping_ = false;
  bool wake_ = false;
  int busy_ = 0;
  std::map<int64_t, std::shared_ptr<Running>> running_;

  std::unique_ptr<tbb::global_control> parallelism_;
  std::unique_ptr<tbb::task_arena> arena_;
  std::thread dispatcher_;
};

}  // namespace phri::server
