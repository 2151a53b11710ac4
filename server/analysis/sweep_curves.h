// Learning curves of a sweep (docs/metrics.md): per condition and epoch, the mean and standard
// deviation over the jobs (seeds) that have reached that epoch of the validation MSEs and the
// training loss; and the test open-loop error against the horizon. A row is one condition at one
// grid point (analysis/grid_series.h) and carries that point as "grid". Pure functions.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "analysis/grid_series.h"
#include "store/store.h"

namespace phri::server {

// {"conditions": [{condition, grid, epochs: [...], n: [...], loss, action_mse, obs_mse,
// policy_mse: {mean: [...], std: [...]}}]} in the order of `series`. std is the sample standard
// deviation (n − 1; 0 for a single seed).
nlohmann::json learning_curves(const std::vector<Series>& series,
                               const std::vector<JobEpochs>& jobs);

// Test open-loop error against the horizon: {"horizon": K, "conditions": [{condition, grid, n,
// rollout_obs_mse, dyn_rollout_obs_mse: {mean: [K], std: [K]}}]} over the succeeded jobs with
// test results, in the order of `series` (K = the longest curve; n = 0 rows have empty
// arrays).
nlohmann::json open_loop_curves(const std::vector<Series>& series,
                                const std::vector<JobRecord>& jobs);

}  // namespace phri::server
