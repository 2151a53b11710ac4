-- Idempotent sweep creation and checkpoint entity tags.

CREATE TABLE idempotency_keys (
  key TEXT PRIMARY KEY,
  request_hash TEXT NOT NULL,               -- hash of the request body the key was first used with
  sweep_id INTEGER NOT NULL REFERENCES sweeps(id),
  created_at REAL NOT NULL
);

ALTER TABLE jobs ADD COLUMN checkpoint_etag TEXT;
