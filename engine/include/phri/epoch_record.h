// What one evaluation of a split and one epoch of training measure (docs/metrics.md): the pooled
// MSEs, the open-loop curves, the epoch's loss and time, and their JSON shapes. Plain values.
#pragma once

#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "phri/status.h"

namespace phri {

// Pooled MSEs in normalized units over steps t = 0 … T-2 (docs/metrics.md).
struct SplitMetrics {
  double obs_mse = 0;
  double action_mse = 0;  // ã_t (π mean for +D, ones for -D) against a_t
  double policy_mse = 0;  // π mean against a_t, whatever D is
  // Open-loop MSEs per horizon k = 1 … K (index k − 1; phri/open_loop.h): memory-driven and
  // dynamics-driven. Empty when no trajectory of the split has a start.
  std::vector<double> rollout_obs_mse = {};
  std::vector<double> dyn_rollout_obs_mse = {};
};

// The metrics a sweep table compares, by name and in column order: action_mse, obs_mse,
// policy_mse, then rollout_obs_mse_k<k> and dyn_rollout_obs_mse_k<k> for k = 1, 10, 30 (NaN
// where a curve is shorter).
std::vector<std::pair<std::string, double>> named_metrics(const SplitMetrics& metrics);

struct EpochRecord {
  int epoch = 0;    // 1-based
  double loss = 0;  // mean training L_t over the epoch's steps
  SplitMetrics val;
  double seconds = 0;  // wall time of the epoch
  // The validation objective (docs/metrics.md#validation-objective): the training loss on the
  // validation split with zero noise, per (trajectory, step); NaN when not measured.
  double val_loss = std::numeric_limits<double>::quiet_NaN();
};

// The epoch with the lowest finite val_loss (the earliest of equal ones), 1-based; 0 when none
// has one.
int best_epoch(const std::vector<EpochRecord>& epochs);

// JSON shapes of the results (metrics.json of phri train, the API's metrics): a SplitMetrics is
// {"obs_mse", "action_mse", "policy_mse", "rollout_obs_mse": [K], "dyn_rollout_obs_mse": [K]}
// (NaN, for an empty split, becomes null; the rollout arrays may be absent on input); an epoch
// {"epoch", "loss", "val_loss", "val": {...}, "seconds"} (val_loss may be absent on input).
nlohmann::json to_json(const SplitMetrics& metrics);
nlohmann::json to_json(const EpochRecord& record);
Result<SplitMetrics> split_metrics_from_json(const nlohmann::json& j);
Result<EpochRecord> epoch_record_from_json(const nlohmann::json& j);

}  // namespace phri
