// Datasets of pHRI trajectories and their folder format (docs/formats.md#dataset-folder):
// manifest.json plus one CSV per trajectory with header o0..o{n-1},a0..a{m-1}. Values are kept raw
// (unnormalized) in double; normalization holds the training-split z-score statistics.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "phri/status.h"
#include "phri/tensor.h"

namespace phri {

struct Trajectory {
  std::string file;                           // CSV file name inside the folder
  std::string split;                          // "train" | "val" | "test"
  std::map<std::string, std::string> labels;  // motion, arm, speed (others allowed)
  MatrixD obs;                                // [T, obs_dim], raw units
  MatrixD act;                                // [T, act_dim], raw units
};

struct Normalization {
  VectorD obs_mean, obs_std, act_mean, act_std;
};

struct Dataset {
  std::string name;
  double dt = 1.0 / 30.0;
  int obs_dim = 0;
  int act_dim = 0;
  std::vector<Trajectory> trajectories;
  Normalization normalization;
};

// Z-score statistics over all steps of all training trajectories (population std; a std below
// 1e-12 is taken as 1). Fails when there is no training trajectory.
Result<Normalization> compute_normalization(const Dataset& dataset);

// Reads and validates a dataset folder. Every error names the file and, where it applies, the
// row (1-based, header = row 1) and column. Normalization is computed when the manifest has none.
Result<Dataset> read_dataset(const std::string& dir);

// Takes one trajectory of a streamed read: the dataset's fields (normalization included, each
// trajectory's entry without values), the trajectory's index and the trajectory with values.
using TrajectorySink =
    std::function<Status(const Dataset& header, size_t index, const Trajectory& trajectory)>;

// Whether a streamed read computes the normalization a manifest lacks.
enum class MissingNormalization { kCompute, kLeaveEmpty };

// Reads and validates the folder as read_dataset does, one trajectory in memory at a time: each
// goes to sink in manifest order, then is dropped. Returns the header (no values). Without a
// normalization in the manifest, kCompute reads the training CSVs twice more to compute it
// before the sink sees any trajectory; kLeaveEmpty leaves the header's normalization empty.
Result<Dataset> read_dataset_streamed(
    const std::string& dir, const TrajectorySink& sink,
    MissingNormalization missing = MissingNormalization::kCompute);

// The values of trajectory `index` of the folder whose header (as read_dataset_streamed returns
// it) is given, read from its CSV and validated as read_dataset does. InvalidArgument for an
// index out of range.
Result<Trajectory> read_trajectory(const std::string& dir, const Dataset& header, size_t index);

// Writes the folder (manifest.json + CSVs), each file to a temporary name, flushed, then renamed.
// The manifest gets dataset.normalization, or the computed one when that is empty. Fails with
// InvalidArgument (nothing written) on a bad file name, split, shape or non-finite value.
Status write_dataset(const Dataset& dataset, const std::string& dir);

// The trajectory's CSV text: header o0..o{n-1},a0..a{m-1}, one row per step, each value in the
// shortest form that reads back to the same double.
std::string trajectory_csv(const Trajectory& trajectory);

// Indices of the trajectories of one split, in dataset order.
std::vector<int> split_indices(const Dataset& dataset, const std::string& split);

}  // namespace phri
