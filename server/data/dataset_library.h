// The data folder's datasets: docs/formats.md#dataset-folder folders at <data>/datasets/<id>/, each
// with its row in the store; for the few last used, their index (manifest and step counts, for
// downloads) and their data staged for jobs and their folders packed for workers (datasets never
// change once added); their baselines, kept in their folders. Thread-safe.
#pragma once

#include <cstdint>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "phri/dataset.h"
#include "phri/job_data.h"
#include "store/store.h"

namespace phri::server {

// A dataset without its values: the manifest's fields and entries (a normalization only where
// the manifest has one), and each trajectory's steps.
struct DatasetIndex {
  Dataset header;
  std::vector<int64_t> steps;
};

class DatasetLibrary {
 public:
  // data_dir: the data folder; datasets live in its "datasets" and partial ones in its "tmp".
  DatasetLibrary(Store& store, std::string data_dir);

  // Writes the dataset as a new folder (through a temporary folder renamed into place) and adds
  // its row; source is "simulator" or "import", params what made it; a key is recorded with the
  // row (Store::insert_dataset).
  Result<DatasetRecord> add(const Dataset& dataset, const std::string& source,
                            const nlohmann::json& params, const IdempotencyKey& key = {});
  // Adds an already written and validated folder (an unpacked import) by moving it into place,
  // and keeps the index its validation read (as index() would read it from the folder).
  Result<DatasetRecord> add_folder(const std::string& folder, const Dataset& dataset,
                                   const nlohmann::json& params, DatasetIndex index,
                                   const IdempotencyKey& key = {});
  // The dataset's index, read once from its folder (every file validated, one trajectory in
  // memory at a time). NotFound (field "id") for an unknown id.
  Result<std::shared_ptr<const DatasetIndex>> index(int64_t id);
  // Trajectory i of the dataset with its values, read from its file.
  Result<Trajectory> trajectory(int64_t id, const DatasetIndex& index, size_t i) const;
  // The dataset staged for jobs (in <data>/tmp, one trajectory in memory at a time), once for
  // all the jobs that train on it while it is among the last used. NotFound as load.
  Result<std::shared_ptr<const JobData>> load_job_data(int64_t id);

  // The dataset's baselines (phri/baselines.h, to_json's shape) with a rank-k code of
  // state_dim (1 … kMaxBaselineStateDim): computed from its folder on the first call for that
  // size, kept in the folder as baselines-k<state_dim>.json (written elsewhere, then renamed in
  // whole) and read from there afterwards. Concurrent first calls for one size compute once.
  // NotFound (field "id") for an unknown id; InvalidArgument (field "state_dim") for a size
  // out of range; FailedPrecondition when the training split has no step to fit on.
  Result<nlohmann::json> baselines(int64_t id, int state_dim);
  static constexpr int kMaxBaselineStateDim = 32;

  // The path of the dataset's folder packed as a tar archive (data/archive_export.h), for workers
  // to fetch: packed on the first call into <data>/tmp and kept there while the server runs.
  // NotFound (field "id") for an unknown id; IoError when it cannot be packed.
  Result<std::string> archive(int64_t id);

  // Why the dataset was found damaged when its files were read (a file missing, cut short, no
  // longer parsing, or with another step count than when first read), as the message of the
  // FailedPrecondition (field "id") that index(), trajectory(), load_job_data() and baselines()
  // return for it from then on; nothing while it reads back whole. The mark is kept while the
  // server runs: a dataset is never repaired in place.
  std::optional<std::string> damage(int64_t id) const;

  std::string folder(int64_t id) const;
  // A fresh, not yet existing path under <data>/tmp for partial work.
  std::string temp_path(const std::string& stem);
  // Removes what partial work a previous process left in <data>/tmp.
  Status clear_temp();

 private:
  // Marks the dataset damaged when `why` says its files are not what was written (InvalidArgument,
  // NotFound) and returns the FailedPrecondition saying so; other failures (I/O) are returned as
  // the server's fault, unmarked.
  Status damaged(int64_t id, const Status& why) const;
  // The FailedPrecondition of a dataset already marked damaged, else Ok.
  Status refuse_damaged(int64_t id) const;

  Result<DatasetRecord> insert(const std::string& staged, const Dataset& dataset,
                               const std::string& source, const nlohmann::json& params,
                               const IdempotencyKey& key = {});

  template <typename T>
  using Cache = std::list<std::pair<int64_t, std::shared_ptr<const T>>>;  // most recent first
  // The cached value of id, moved to the front; nullptr when there is none.
  template <typename T>
  std::shared_ptr<const T> find_cached(Cache<T>& cache, int64_t id);
  // Caches value for id, unless another thread did meanwhile: returns the value kept.
  template <typename T>
  std::shared_ptr<const T> keep_cached(Cache<T>& cache, int64_t id, std::shared_ptr<const T> value);

  static constexpr size_t kCached = 4;
  Store& store_;
  const std::string data_dir_;
  mutable std::mutex mu_;
  mutable std::map<int64_t, std::string> damaged_;  // under mu_: id → why
  // One per dataset (under mu_): a dataset's archive is packed once, while another's may be.
  std::map<int64_t, std::shared_ptr<std::mutex>> archive_locks_;
  // One per dataset and state_dim (under mu_): its baselines are computed once.
  std::map<std::pair<int64_t, int>, std::shared_ptr<std::mutex>> baseline_locks_;
  uint64_t temp_counter_ = 0;
  Cache<DatasetIndex> indexes_;
  Cache<JobData> staged_;
};

// A dataset's row fields from the dataset itself (counts per split, dimensions).
DatasetRecord describe_dataset(const Dataset& dataset);

}  // namespace phri::server
