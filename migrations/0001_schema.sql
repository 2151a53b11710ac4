-- Datasets, sweeps, jobs and what training produces (README.md#api-apiv1). Times are Unix
-- seconds (REAL).

CREATE TABLE datasets (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  name TEXT NOT NULL,
  source TEXT NOT NULL CHECK (source IN ('simulator', 'import')),
  params TEXT NOT NULL DEFAULT '{}',        -- JSON: the simulator's parameters, or {}
  dt REAL NOT NULL,
  obs_dim INTEGER NOT NULL,
  act_dim INTEGER NOT NULL,
  trajectories INTEGER NOT NULL,
  splits TEXT NOT NULL,                     -- JSON: {"train": n, "val": n, "test": n}
  created_at REAL NOT NULL
);

CREATE TABLE sweeps (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  name TEXT NOT NULL,
  dataset_id INTEGER NOT NULL REFERENCES datasets(id),
  preset TEXT NOT NULL,
  config TEXT NOT NULL,                     -- JSON: every config key after the overrides
  overrides TEXT NOT NULL DEFAULT '{}',     -- JSON: the request's "config" object
  conditions TEXT NOT NULL,                 -- JSON: ["+D+A+C", ...]
  seeds TEXT NOT NULL,                      -- JSON: [0, 1, ...]
  created_at REAL NOT NULL
);

CREATE TABLE jobs (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  sweep_id INTEGER NOT NULL REFERENCES sweeps(id),
  condition TEXT NOT NULL,
  seed INTEGER NOT NULL,
  state TEXT NOT NULL DEFAULT 'queued'
    CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
  progress REAL NOT NULL DEFAULT 0,         -- 0 … 1
  epoch INTEGER NOT NULL DEFAULT 0,         -- last finished epoch
  error TEXT,
  attempts INTEGER NOT NULL DEFAULT 0,      -- times the executor started it
  created_at REAL NOT NULL,
  started_at REAL,
  finished_at REAL
);
CREATE INDEX jobs_by_state ON jobs(state, sweep_id, id);
CREATE INDEX jobs_by_sweep ON jobs(sweep_id, id);

-- Metrics are NULL where they are undefined (NaN: an empty split, a non-finite loss).
CREATE TABLE epochs (
  job_id INTEGER NOT NULL REFERENCES jobs(id),
  epoch INTEGER NOT NULL,
  loss REAL,
  val_obs_mse REAL,
  val_action_mse REAL,
  val_policy_mse REAL,
  seconds REAL NOT NULL,
  PRIMARY KEY (job_id, epoch)
) WITHOUT ROWID;

CREATE TABLE test_results (
  job_id INTEGER PRIMARY KEY REFERENCES jobs(id),
  obs_mse REAL,
  action_mse REAL,
  policy_mse REAL
);

CREATE TABLE latents (
  job_id INTEGER NOT NULL REFERENCES jobs(id),
  trajectory INTEGER NOT NULL,              -- index in the dataset
  split TEXT NOT NULL,
  labels TEXT NOT NULL,                     -- JSON object
  steps INTEGER NOT NULL,
  state_dim INTEGER NOT NULL,
  states BLOB NOT NULL,                     -- float32 little-endian, [steps, state_dim]
  PRIMARY KEY (job_id, trajectory)
) WITHOUT ROWID;
