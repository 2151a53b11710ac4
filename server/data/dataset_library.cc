#include "data/dataset_library.h"

#include <unistd.h>

#include <cstdio>
#include <filesystem>

#include "data/archive_export.h"
#include "phri/baselines.h"
#include "phri/file_io.h"
#include "store/clock.h"

namespace phri::server {
namespace {

namespace fs = std::filesystem;

Status unreadable(int64_t id, const Status& why) {
  return Status::Internal("dataset " + std::to_string(id) +
                          " cannot be read from the data folder: " + why.message());
}

}  // namespace

DatasetRecord describe_dataset(const Dataset& dataset) {
  DatasetRecord r;
  r.name = dataset.name;
  r.dt = dataset.dt;
  r.obs_dim = dataset.obs_dim;
  r.act_dim = dataset.act_dim;
  r.trajectories = static_cast<int>(dataset.trajectories.size());
  r.splits = {{"train", 0}, {"val", 0}, {"test", 0}};
  for (const Trajectory& t : dataset.trajectories) {
    r.splits[t.split] = r.splits.value(t.split, 0) + 1;
  }
  return r;
}

DatasetLibrary::DatasetLibrary(Store& store, std::string data_dir)
    : store_(store), data_dir_(std::move(data_dir)) {}

std::string DatasetLibrary::folder(int64_t id) const {
  return (fs::path(data_dir_) / "datasets" / std::to_string(id)).string();
}

std::string DatasetLibrary::temp_path(const std::string& stem) {
  uint64_t n;
  {
    std::lock_guard<std::mutex> lock(mu_);
    n = ++temp_counter_;
  }
  return (fs::path(data_dir_) / "tmp" /
          (stem + "-" + std::to_string(::getpid()) + "-" + std::to_string(n)))
      .string();
}

Status DatasetLibrary::clear_temp() {
  const std::string tmp = (fs::path(data_dir_) / "tmp").string();
  Status s = remove_all(tmp);
  if (!s.ok()) return s;
  return make_dirs(tmp);
}

Result<DatasetRecord> DatasetLibrary::insert(const std::string& staged, const Dataset& dataset,
                                             const std::string& source,
                                             const nlohmann::json& params,
                                             const IdempotencyKey& key) {
  DatasetRecord record = describe_dataset(dataset);
  record.source = source;
  record.params = params;
  record.created_at = unix_now();
  Status s = make_dirs((fs::path(data_dir_) / "datasets").string());
  if (!s.ok()) return s;
  // The folder is renamed into place inside the row's transaction: a crash leaves either both
  // or a folder without a row, which the next dataset of that id replaces.
  Result<int64_t> id = store_.insert_dataset(
      record,
      [&](int64_t new_id) {
        const std::string target = folder(new_id);
        Status r = remove_all(target);
        if (!r.ok()) return r;
        return rename_durable(staged, target);
      },
      key);
  if (!id.ok()) {
    remove_all(staged);
    return id.status();
  }
  record.id = *id;
  return record;
}

Result<DatasetRecord> DatasetLibrary::add(const Dataset& dataset, const std::string& source,
                                          const nlohmann::json& params, const IdempotencyKey& key) {
  const std::string staged = temp_path("dataset");
  Status s = make_dirs(staged);
  if (s.ok()) s = write_dataset(dataset, staged);
  if (!s.ok()) {
    remove_all(staged);
    return s;
  }
  return insert(staged, dataset, source, params, key);
}

Result<DatasetRecord> DatasetLibrary::add_folder(const std::string& folder, const Dataset& dataset,
                                                 const nlohmann::json& params, DatasetIndex index,
                                                 const IdempotencyKey& key) {
  Result<DatasetRecord> record = insert(folder, dataset, "import", params, key);
  if (record.ok()) {
    keep_cached(indexes_, record->id, std::make_shared<const DatasetIndex>(std::move(index)));
  }
  return record;
}

Result<std::shared_ptr<const DatasetIndex>> DatasetLibrary::index(int64_t id) {
  if (Status s = refuse_damaged(id); !s.ok()) return s;
  if (auto hit = find_cached(indexes_, id)) return hit;
  Result<DatasetRecord> row = store_.dataset(id);
  if (!row.ok()) return row.status();
  auto index = std::make_shared<DatasetIndex>();
  Result<Dataset> header = read_dataset_streamed(
      folder(id),
      [&](const Dataset&, size_t, const Trajectory& t) {
        index->steps.push_back(t.obs.rows());
        return Status::Ok();
      },
      MissingNormalization::kLeaveEmpty);  // the routes show values as stored
  if (!header.ok()) return damaged(id, header.status());
  index->header = std::move(*header);
  return keep_cached(indexes_, id, std::shared_ptr<const DatasetIndex>(std::move(index)));
}

Result<Trajectory> DatasetLibrary::trajectory(int64_t id, const DatasetIndex& index,
                                              size_t i) const {
  if (Status s = refuse_damaged(id); !s.ok()) return s;
  Result<Trajectory> t = read_trajectory(folder(id), index.header, i);
  if (!t.ok()) return damaged(id, t.status());
  if (i < index.steps.size() && t->obs.rows() != index.steps[i]) {
    return damaged(id, Status::InvalidArgument(index.header.trajectories[i].file + " now has " +
                                               std::to_string(t->obs.rows()) + " steps, " +
                                               std::to_string(index.steps[i]) +
                                               " when the dataset was first read"));
  }
  return t;
}

std::optional<std::string> DatasetLibrary::damage(int64_t id) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = damaged_.find(id);
  if (it == damaged_.end()) return std::nullopt;
  return it->second;
}

Status DatasetLibrary::refuse_damaged(int64_t id) const {
  std::optional<std::string> why = damage(id);
  if (!why) return Status::Ok();
  return Status::FailedPrecondition(*why).with_field("id");
}

Status DatasetLibrary::damaged(int64_t id, const Status& why) const {
  if (why.code() != Status::Code::kInvalidArgument && why.code() != Status::Code::kNotFound) {
    return unreadable(id, why);
  }
  const std::string name = std::to_string(id);
  const std::string message =
      "dataset " + name + " is damaged: " + why.message() +
      " (found when its files were read); it is not used until its folder datasets/" + name +
      "/ is restored from a backup and the server restarted, or delete it and make it again";
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (damaged_.emplace(id, message).second) std::fprintf(stderr, "phri: %s\n", message.c_str());
  }
  return refuse_damaged(id);
}

Result<std::string> DatasetLibrary::archive(int64_t id) {
  std::shared_ptr<std::mutex> dataset_lock;
  {
    std::lock_guard<std::mutex> lock(mu_);
    std::shared_ptr<std::mutex>& slot = archive_locks_[id];
    if (!slot) slot = std::make_shared<std::mutex>();
    dataset_lock = slot;
  }
  // The first request packs; the others for that dataset wait for it, then find the file.
  std::lock_guard<std::mutex> lock(*dataset_lock);
  const std::string path =
      (fs::path(data_dir_) / "tmp" / ("dataset-" + std::to_string(id) + ".tar")).string();
  std::error_code ec;
  if (fs::exists(path, ec)) return path;
  Result<DatasetRecord> row = store_.dataset(id);
  if (!row.ok()) return row.status();
  // Packed under another name first: a request never finds a half-written archive.
  const std::string partial = temp_path("dataset-" + std::to_string(id) + "-tar");
  Status s = pack_folder(folder(id), partial);
  if (s.ok()) s = rename_durable(partial, path);
  if (!s.ok()) {
    remove_all(partial);
    return s;
  }
  return path;
}

Result<nlohmann::json> DatasetLibrary::baselines(int64_t id, int state_dim) {
  if (state_dim < 1 || state_dim > kMaxBaselineStateDim) {
    return Status::InvalidArgument("state_dim must be an integer in [1, " +
                                   std::to_string(kMaxBaselineStateDim) + "], got " +
                                   std::to_string(state_dim))
        .with_field("state_dim");
  }
  Result<DatasetRecord> row = store_.dataset(id);
  if (!row.ok()) return row.status();
  if (Status damage = refuse_damaged(id); !damage.ok()) return damage;
  std::shared_ptr<std::mutex> size_lock;
  {
    std::lock_guard<std::mutex> lock(mu_);
    std::shared_ptr<std::mutex>& slot = baseline_locks_[{id, state_dim}];
    if (!slot) slot = std::make_shared<std::mutex>();
    size_lock = slot;
  }
  // The first request computes; the others for that size wait for it, then read the file.
  std::lock_guard<std::mutex> lock(*size_lock);
  const std::string name = "baselines-k" + std::to_string(state_dim) + ".json";
  const std::string path = (fs::path(folder(id)) / name).string();
  Result<std::string> kept = read_file(path);
  if (kept.ok()) {
    nlohmann::json parsed = nlohmann::json::parse(*kept, nullptr, false);
    if (!parsed.is_discarded()) return parsed;  // else computed again and replaced
  } else if (kept.status().code() != Status::Code::kNotFound) {
    return kept.status();
  }
  BaselineOptions options;
  options.state_dim = state_dim;
  Result<Baselines> computed = compute_baselines_folder(folder(id), options);
  if (!computed.ok()) {
    const Status& s = computed.status();
    return s.code() == Status::Code::kFailedPrecondition ? s : damaged(id, s);
  }
  nlohmann::json out = to_json(*computed);
  // Written under another name first: a reader never finds a half-written file.
  const std::string partial = temp_path("dataset-" + std::to_string(id) + "-" + name);
  Status s = make_dirs(fs::path(partial).parent_path().string());
  if (s.ok()) s = write_file_atomic(partial, out.dump());
  if (s.ok()) s = rename_durable(partial, path);
  if (!s.ok()) {
    remove_all(partial);
    return s;
  }
  return out;
}

Result<std::shared_ptr<const JobData>> DatasetLibrary::load_job_data(int64_t id) {
  if (Status damage = refuse_damaged(id); !damage.ok()) return damage;
  if (auto hit = find_cached(staged_, id)) return hit;
  Result<DatasetRecord> row = store_.dataset(id);
  if (!row.ok()) return row.status();
  const std::string scratch = (fs::path(data_dir_) / "tmp").string();
  Status s = make_dirs(scratch);
  if (!s.ok()) return s;
  Result<JobData> staged = stage_dataset_folder(folder(id), scratch);
  if (!staged.ok()) return damaged(id, staged.status());
  return keep_cached(staged_, id, std::make_shared<const JobData>(std::move(*staged)));
}

template <typename T>
std::shared_ptr<const T> DatasetLibrary::find_cached(Cache<T>& cache, int64_t id) {
  std::lock_guard<std::mutex> lock(mu_);
  for (auto it = cache.begin(); it != cache.end(); ++it) {
    if (it->first == id) {
      cache.splice(cache.begin(), cache, it);
      return cache.front().second;
    }
  }
  return nullptr;
}

template <typename T>
std::shared_ptr<const T> DatasetLibrary::keep_cached(Cache<T>& cache, int64_t id,
                                                     std::shared_ptr<const T> value) {
  std::lock_guard<std::mutex> lock(mu_);
  for (const auto& [cached_id, cached] : cache) {
    if (cached_id == id) return cached;  // loaded meanwhile by another thread
  }
  cache.emplace_front(id, std::move(value));
  if (cache.size() > kCached) cache.pop_back();
  return cache.front().second;
}

}  // namespace phri::server
