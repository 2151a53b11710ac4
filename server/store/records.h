// What the store holds and returns: datasets, sweeps and their jobs with the counts derived
// from them and their provenance, worker leases, paging, per-epoch records, and a job's latent
// separability with the JSON the store keeps of it. Plain values; the functions are pure.
#pragma once

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "phri/epoch_record.h"

namespace phri::server {

enum class JobState { kQueued, kRunning, kSucceeded, kFailed, kCancelled };
const char* to_string(JobState state);
// "queued", "running", ... ; nullopt for anything else.
std::optional<JobState> parse_job_state(const std::string& text);
// Succeeded, failed or cancelled.
bool is_final(JobState state);

struct DatasetRecord {
  int64_t id = 0;
  std::string name;
  std::string source;  // "simulator" | "import"
  nlohmann::json params = nlohmann::json::object();
  double dt = 0;
  int obs_dim = 0;
  int act_dim = 0;
  int trajectories = 0;
  nlohmann::json splits = nlohmann::json::object();  // {"train": n, "val": n, "test": n}
  double created_at = 0;
};

struct JobCounts {
  int64_t queued = 0, running = 0, succeeded = 0, failed = 0, cancelled = 0;
  int64_t total() const { return queued + running + succeeded + failed + cancelled; }
};

struct SweepRecord {
  int64_t id = 0;
  std::string name;
  int64_t dataset_id = 0;
  std::string preset;
  nlohmann::json config;     // every config key (docs/model.md#training)
  nlohmann::json overrides;  // the request's "config" object
  std::vector<std::string> conditions;
  std::vector<uint64_t> seeds;
  // Config keys and their values, one job per condition × grid point × seed; {} without a grid.
  nlohmann::json grid = nlohmann::json::object();
  double created_at = 0;
  std::string notes;
  std::vector<std::string> tags;
  // Derived from the sweep's jobs.
  std::string state;  // queued | running | succeeded | failed | cancelled
  JobCounts counts;
  double work_done = 0;     // Σ progress over jobs that are not final, plus 1 per final job
  double trained_work = 0;  // Σ progress over queued, running and succeeded jobs
  std::optional<double> started_at;   // first job start
  std::optional<double> finished_at;  // last job end, once every job is final
};

// What trained a job that succeeded or failed, and what its training cost
// (migrations/0010_job_provenance.sql, docs/api.md#job-provenance).
struct JobProvenance {
  std::string version;     // phri's version
  std::string commit;      // the git commit phri was built from, "-dirty" or "unknown"
  std::string executor;    // "local" or "slurm"
  std::string host;        // the host name of the machine that trained it
  int threads = 1;         // training threads
  double cpu_seconds = 0;  // CPU time of the training (what is counted: docs/api.md)
  double peak_rss_mb = 0;  // peak resident set of the process that trained it, MiB
  double train_wall_seconds = 0;
};

struct JobRecord {
  int64_t id = 0;
  int64_t sweep_id = 0;
  int64_t dataset_id = 0;
  std::string condition;
  uint64_t seed = 0;
  JobState state = JobState::kQueued;
  double progress = 0;
  int epoch = 0;  // last finished epoch
  std::string error;
  int attempts = 0;
  nlohmann::json config;                           // the sweep's config with the grid point
  nlohmann::json grid = nlohmann::json::object();  // the job's grid point; {} without a grid
  std::string name, notes;
  std::vector<std::string> tags;
  double created_at = 0;
  std::optional<double> started_at, finished_at;
  std::string checkpoint_etag;
  std::optional<SplitMetrics> test;       // of the last epoch's model
  int best_epoch = 0;                     // the lowest validation objective's; 0: not recorded
  std::optional<SplitMetrics> best_test;  // of that epoch's model
  // Recorded when it succeeded or failed; nullopt before that and for jobs finished before
  // provenance was recorded.
  std::optional<JobProvenance> provenance;
};

// A creating request's Idempotency-Key and a hash of what it asked for (both empty: none).
struct IdempotencyKey {
  std::string key;
  std::string request_hash;
};

struct NewSweep {
  std::string name;
  int64_t dataset_id = 0;
  std::string preset;
  nlohmann::json config;
  nlohmann::json overrides;
  std::vector<std::string> conditions;
  std::vector<uint64_t> seeds;
  nlohmann::json grid = nlohmann::json::object();  // the request's grid, values as in config
  // The grid's points, one job per condition × point × seed (conditions outer, seeds inner);
  // [{}] without a grid.
  std::vector<nlohmann::json> points = {nlohmann::json::object()};
  std::string idempotency_key;  // empty: none
  std::string request_hash;     // what the key was used with
  double created_at = 0;
};

struct CreatedSweep {
  SweepRecord sweep;
  std::vector<int64_t> jobs;
  bool replayed = false;  // the idempotency key was seen before with the same request
};

// A job handed to a cluster scheduler (see migrations/0004_worker_leases.sql).
struct WorkerLease {
  int64_t job_id = 0;
  std::string token;         // the worker's bearer token
  std::string scheduler_id;  // the scheduler's id for the job; empty until submitted
  double submitted_at = 0;
};

struct Page {
  int64_t limit = 50;
  int64_t offset = 0;
};

template <typename T>
struct Listing {
  std::vector<T> items;
  int64_t total = 0;
};

// Epoch records of one job, for the sweep's learning curves.
struct JobEpochs {
  int64_t job_id = 0;
  std::string condition;
  nlohmann::json grid = nlohmann::json::object();  // the job's grid point
  std::vector<EpochRecord> epochs;
};

// One label key's k-NN scores.
struct KnnScore {
  double point_accuracy = 0;  // fraction of test points whose vote is their label
  int trajectories = 0;       // test trajectories, each voting by the majority of its points
  int correct = 0;            // trajectories whose majority is their label
};

struct LatentSeparability {
  std::optional<double> silhouette;     // nullopt: fewer than 2 label tuples among test points
  std::map<std::string, KnnScore> knn;  // per label key every trajectory has; missing: no data
  // False for what was recorded before the per-trajectory vote and the silhouette on every
  // point (a plain accuracy per key): such a record is to be scored again.
  bool current = true;
};

// The knn map as the store keeps it: {"motion": {"point_accuracy", "trajectories",
// "correct"}, …}.
nlohmann::json knn_to_json(const std::map<std::string, KnnScore>& knn);
// The inverse; a key holding a plain number (the older record of the point accuracy alone)
// gives that accuracy with no trajectories and clears *current. Values of another shape are
// left out.
std::map<std::string, KnnScore> knn_from_json(const nlohmann::json& knn, bool* current);

}  // namespace phri::server
