// What the API and the service ask of whatever runs the jobs: the local executor (TBB slots in
// this process) or the Slurm executor (one cluster job per phri job). Implementations are
// thread-safe.
#pragma once

#include <cstdint>
#include <string>

#include "phri/status.h"
#include "store/store.h"

namespace phri::server {

class JobExecutor {
 public:
  virtual ~JobExecutor() = default;

  // Takes over the jobs a previous process left unfinished and starts dispatching.
  virtual Status start() = 0;
  // Wakes the dispatcher: jobs were queued.
  virtual void notify() = 0;
  // Queued: cancelled at once. Running: asked to stop (the returned state is then running while
  // it stops, or cancelled when it stopped at once). FailedPrecondition for a job that has
  // already finished; NotFound for an unknown id.
  virtual Result<JobState> cancel(int64_t job_id) = 0;
  // A failed or cancelled job goes back to the queue from scratch (its results and folder are
  // dropped). FailedPrecondition in any other state.
  virtual Status retry(int64_t job_id) = 0;
  // Stops dispatching; jobs this process trains go back to the queue. Blocks until that is
  // done. Idempotent.
  virtual void shutdown() = 0;

  // Jobs that may train at once, and those training now.
  virtual int slots() const = 0;
  virtual int busy_slots() const = 0;
  // "local" or "slurm".
  virtual const char* kind() const = 0;
};

}  // namespace phri::server
