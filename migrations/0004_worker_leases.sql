-- Jobs handed to a cluster scheduler (the Slurm executor): the secret the job's worker proves
-- itself with and the scheduler's id for it. A lease lives while its job is queued or running
-- under the scheduler and stays after the job ends, so that a worker's repeated final report is
-- recognised; it goes when the job is taken back (requeued, cancelled or retried).

CREATE TABLE worker_leases (
  job_id INTEGER PRIMARY KEY REFERENCES jobs(id),
  token TEXT NOT NULL,                      -- the worker's bearer token
  scheduler_id TEXT NOT NULL DEFAULT '',    -- e.g. the Slurm job id; '' until submitted
  submitted_at REAL NOT NULL
);
