-- How well each succeeded job's latent space separates the dataset's conditions
-- (docs/metrics.md#separability).

CREATE TABLE separability (
  job_id INTEGER PRIMARY KEY REFERENCES jobs(id),
  silhouette REAL,                          -- test points by label tuple; NULL: undefined
  knn TEXT NOT NULL DEFAULT '{}'            -- JSON: {"motion": accuracy, "arm": …, "speed": …}
);
