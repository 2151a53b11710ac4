// A job's data as the trainer reads it (docs/model.md#epochs-and-batches): every trajectory
// z-scored with the dataset's normalization, in float32, in a scratch file that is unlinked as soon
// as it is open and read a window of steps at a time. In memory stays only what a job needs to know
// of each trajectory, so a job's memory does not grow with the trajectories' length. Reads are
// const and thread-safe; the file goes when the last copy of the JobData does.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "phri/dataset.h"
#include "phri/status.h"

namespace phri {

struct TrajectoryInfo {
  std::string split;                          // "train" | "val" | "test" (others allowed)
  std::map<std::string, std::string> labels;  // motion, arm, speed, ...
  int steps = 0;                              // T
};

class JobData {
 public:
  int obs_dim() const { return obs_dim_; }
  int act_dim() const { return act_dim_; }
  // Floats per step in the file: o_t then a_t.
  int step_width() const { return obs_dim_ + act_dim_; }
  const Normalization& normalization() const { return normalization_; }
  const std::vector<TrajectoryInfo>& trajectories() const { return trajectories_; }
  // FNV-1a over each trajectory's split and raw values, then the normalization: equal for
  // equal datasets, whichever way they were staged.
  uint64_t fingerprint() const { return fingerprint_; }

  // Steps [t0, t0 + count) of trajectory i, normalized, into out (row-major
  // [count, step_width()]). The steps must exist; IoError when the file cannot be read.
  Status read(int i, int t0, int count, float* out) const;

 private:
  friend class JobDataWriter;
  struct File;
  std::shared_ptr<const File> file_;
  int obs_dim_ = 0;
  int act_dim_ = 0;
  Normalization normalization_;
  std::vector<TrajectoryInfo> trajectories_;
  std::vector<int64_t> offsets_;  // first float of each trajectory in the file
  uint64_t fingerprint_ = 0;
};

// Stages trajectories one at a time into a new JobData.
class JobDataWriter {
 public:
  // A new unlinked scratch file in scratch_dir. InvalidArgument when a dimension is below 1 or
  // the normalization does not fit them (a size, a non-finite value, a std not above 0);
  // IoError when the file cannot be made.
  static Result<JobDataWriter> create(const std::string& scratch_dir, int obs_dim, int act_dim,
                                      const Normalization& normalization);

  // Appends one trajectory (raw units). InvalidArgument, naming index, for a shape that does
  // not fit the dimensions; IoError when the write fails.
  Status add(size_t index, const Trajectory& trajectory);

  // The staged data, ready to read.
  Result<JobData> finish();

 private:
  JobDataWriter() = default;
  JobData data_;
  int64_t written_ = 0;  // floats in the file
};

// A dataset held in memory, staged.
Result<JobData> stage_dataset(const Dataset& dataset, const std::string& scratch_dir);

// A dataset folder (docs/formats.md#dataset-folder), read and validated as read_dataset does,
// staged with one trajectory in memory at a time.
Result<JobData> stage_dataset_folder(const std::string& dir, const std::string& scratch_dir);

// Indices of the trajectories of one split, in dataset order.
std::vector<int> split_indices(const JobData& data, const std::string& split);

// The folder for temporary files (TMPDIR, else /tmp): where a job without its own scratch
// folder stages its data. IoError when there is none.
Result<std::string> temp_folder();

}  // namespace phri
