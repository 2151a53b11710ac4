-- What trained each job and what its training cost (docs/api.md#job-provenance), written when the
-- job succeeds or fails: the phri binary's version and git commit, the executor and the host,
-- the training threads, CPU and wall seconds of the training, and the peak resident memory of
-- the process that trained it. Jobs that finished before have no row (provenance null).

CREATE TABLE job_provenance (
  job_id INTEGER PRIMARY KEY REFERENCES jobs(id) ON DELETE CASCADE,
  version TEXT NOT NULL,                    -- phri's version
  git_commit TEXT NOT NULL,                 -- short commit, "-dirty" or "unknown"
  executor TEXT NOT NULL,                   -- 'local' or 'slurm'
  host TEXT NOT NULL,                       -- the host name of the machine that trained it
  threads INTEGER NOT NULL,                 -- training threads
  cpu_seconds REAL NOT NULL,                -- CPU time of the training
  peak_rss_mb REAL NOT NULL,                -- peak resident set of the process, MiB
  train_wall_seconds REAL NOT NULL          -- wall time of the training
);
