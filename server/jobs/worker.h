// phri worker: trains one job handed out by a phri server (the Slurm executor) and reports it
// back over the API: fetches the job, its dataset and any resume state; trains with the same
// engine, config and seed as the local executor (so the numbers are the same); sends every
// epoch's record and resume state as it is written, progress every few seconds, then the
// checkpoint and the result, or the failure, with the job's provenance measured here
// (jobs/provenance.h). Stops when the server says the job was cancelled, or when told to from
// outside (a signal: scancel, a time limit). Requests that fail for the network or the
// server's own fault are retried with back-off for retry_seconds. The work folder is removed
// whichever way the job ends; one left by a worker killed outright (SIGKILL) is removed by the
// job's next worker that starts on the same machine.
#pragma once

#include <atomic>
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

// Ok when the job succeeded or was stopped by the server (cancelled, taken back); Cancelled when
// interrupted (set from another thread) stopped it at a step boundary, without a word to the
// server, which finds the job without a worker and queues it again; the training's error
// (after reporting it) or the server's refusal otherwise.
Status run_worker(const WorkerOptions& options, const std::atomic<bool>* interrupted = nullptr);

}  // namespace phri::server
