// phri worker: trains one job handed out by a phri server (the Slurm executor) and reports it
// back over the API: fetches the job, its dataset and any resume state; trains with the same
// engine, config and seed as the local executor (so the numbers are the same); sends every
// epoch's record and resume state as it is written, progress every few seconds, then the
// checkpoint and the result. Stops when the server says the job was cancelled. Requests that
// fail for the network or the server's own fault are retried with back-off for retry_seconds.
#pragma once

#include <cstdint>
#include <string>

#include "phri/status.h"

namespace phri::server {

struct WorkerOptions {
  std::string server_url;  // http://host:port
  std::string token;       // the job's lease token
  int64_t job_id = 0;
  int threads = 1;          // TBB threads for training; results do not depend on it
  std::string work_dir;     // scratch folder (removed at the end); empty: under $TMPDIR
  int retry_seconds = 600;  // how long to keep retrying an unreachable server
};

// Ok when the job succeeded or was stopped by the server (cancelled, taken back); the
// training's error (after reporting it) or the server's refusal otherwise.
Status run_worker(const WorkerOptions& options);

}  // namespace phri::server
