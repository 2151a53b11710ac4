// The data folder's datasets: SPEC §7 folders at <data>/datasets/<id>/, each with its row in the
// store, and an in-memory copy of the few last used for jobs and downloads (datasets never
// change once added). Thread-safe.
#pragma once

#include <cstdint>
#include <list>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>

#include "phri/dataset.h"
#include "store.h"

namespace phri::server {

class DatasetLibrary {
 public:
  // data_dir: the data folder; datasets live in its "datasets" and partial ones in its "tmp".
  DatasetLibrary(Store& store, std::string data_dir);

  // Writes the dataset as a new folder (through a temporary folder renamed into place) and adds
  // its row; source is "simulator" or "import", params what made it.
  Result<DatasetRecord> add(const Dataset& dataset, const std::string& source,
                            const nlohmann::json& params);
  // Adds an already written and validated folder (an unpacked import) by moving it into place.
  Result<DatasetRecord> add_folder(const std::string& folder, const Dataset& dataset,
                                   const nlohmann::json& params);
  // The dataset, read once from its folder. NotFound (field "id") for an unknown id.
  Result<std::shared_ptr<const Dataset>> load(int64_t id);

  std::string folder(int64_t id) const;
  // A fresh, not yet existing path under <data>/tmp for partial work.
  std::string temp_path(const std::string& stem);
  // Removes what partial work a previous process left in <data>/tmp.
  Status clear_temp();

 private:
  Result<DatasetRecord> insert(const std::string& staged, const Dataset& dataset,
                               const std::string& source, const nlohmann::json& params);

  static constexpr size_t kCached = 4;
  Store& store_;
  const std::string data_dir_;
  std::mutex mu_;
  uint64_t temp_counter_ = 0;
  std::list<std::pair<int64_t, std::shared_ptr<const Dataset>>> cache_;  // most recent first
};

// A dataset's row fields from the dataset itself (counts per split, dimensions).
DatasetRecord describe_dataset(const Dataset& dataset);

}  // namespace phri::server
