-- Idempotent dataset creation (POST /datasets with an Idempotency-Key header).

CREATE TABLE dataset_idempotency_keys (
  key TEXT PRIMARY KEY,
  request_hash TEXT NOT NULL,               -- hash of the request body the key was first used with
  dataset_id INTEGER NOT NULL REFERENCES datasets(id),
  created_at REAL NOT NULL
);
