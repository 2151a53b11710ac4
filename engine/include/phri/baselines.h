// Baselines: what a trivial answer scores on a dataset, computed from the data alone (no
// training), to read the model's MSEs against. Everything is in normalized units (the dataset's
// z-score normalization), on the model's steps and pooling: targets o_{t+1} and a_t for
// t = 0 … T−2, with o_{−1} = o_0 and a_{−1} = 0, pooled means over (trajectory, step,
// dimension) accumulated in double. Fits use every step of the training split; scores are for
// the val and test splits. See docs/baselines.md for what each one means.
//
// Observations: `persistence` (ô_{t+1} = o_t); `linear` (ô_{t+1} = W·[o_t, o_{t−1}, a_t, 1], W by
// least squares with a ridge of 1e-6 × the mean of the normal equations' diagonal); `rank_k`
// (o_{t+1} against its own projection on the top k principal components of all training
// observation rows, steps 0 … T−1, mean-centred). Actions: `zero` (the training mean), `ones`
// and `linear` (ã_t = W·[o_t, o_{t−1}, a_{t−1}, 1]). Open loop, from starts t0 = stride,
// 2·stride, … with t0 + horizon ≤ T−1, for k = 1 … horizon: `persistence` (ô_{t0+k} = o_{t0})
// and `linear` iterated on its own predictions with the true actions from o_{t0}, o_{t0−1}.
// Stateless; safe from several threads.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "phri/dataset.h"
#include "phri/status.h"

namespace phri {

struct BaselineOptions {
  int state_dim = 3;  // k of rank_k (the model's state_dim); k ≥ obs_dim keeps every dimension
  int horizon = 30;   // K: open-loop steps after each start
  int stride = 30;    // open-loop starts every this many steps, from this step on
};

// Observation MSEs of one split.
struct ObsBaselines {
  double persistence = 0;
  double linear = 0;
  double rank_k = 0;
};

// Action MSEs of one split.
struct ActionBaselines {
  double zero = 0;
  double ones = 0;
  double linear = 0;
};

// Open-loop observation MSE at k = 1 … horizon (index k − 1).
struct OpenLoopBaselines {
  std::vector<double> persistence;
  std::vector<double> linear;
};

// One split's scores; NaN where the split has nothing to score (no trajectory, no start).
struct SplitBaselines {
  ObsBaselines obs;
  ActionBaselines action;
  OpenLoopBaselines open_loop;
};

struct Baselines {
  int state_dim = 3;
  int horizon = 30;
  int stride = 30;
  SplitBaselines val;
  SplitBaselines test;
};

// The baselines of a dataset held in memory (its normalization, or the one computed from its
// training split when it has none). InvalidArgument for options below 1 (naming the option), a
// trajectory or normalization that does not fit the dimensions, or a non-finite value;
// FailedPrecondition when the training split has no step to fit on.
Result<Baselines> compute_baselines(const Dataset& dataset, const BaselineOptions& options = {});

// The baselines of a dataset folder, read and validated as read_dataset_streamed does, with one
// trajectory in memory at a time: the training trajectories in one pass, then the val and test
// ones read again. Errors as compute_baselines, plus the folder's own.
Result<Baselines> compute_baselines_folder(const std::string& dir,
                                           const BaselineOptions& options = {});

// {"state_dim", "horizon", "stride", "val": {"obs_mse": {"persistence", "linear", "rank_k"},
// "action_mse": {"zero", "ones", "linear"}, "open_loop_obs_mse": {"persistence": [K],
// "linear": [K]}}, "test": {...}}; a value that is not finite (nothing to score) is null.
nlohmann::json to_json(const Baselines& baselines);

}  // namespace phri
