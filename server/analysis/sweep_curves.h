// Learning curves of a sweep (docs/metrics.md): per condition and epoch, the mean and standard
// deviation over the jobs (seeds) that have reached that epoch of the validation MSEs and the
// training loss; and the test open-loop error against the horizon. Pure functions.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "store/store.h"

namespace phri::server {

// {"conditions": [{condition, epochs: [...], n: [...], loss, action_mse, obs_mse, policy_mse:
// {mean: [...], std: [...]}}]} in the order of `conditions`. std is the sample standard deviation
// (n − 1; 0 for a single seed).
nlohmann::json learning_curves(const std::vector<std::string>& conditions,
                               const std::vector<JobEpochs>& jobs);

// Test open-loop error against the horizon: {"horizon": K, "conditions": [{condition, n,
// rollout_obs_mse, dyn_rollout_obs_mse: {mean: [K], std: [K]}}]} over the succeeded jobs with
// test results, in the order of `conditions` (K = the longest curve; n = 0 rows have empty
// arrays).
nlohmann::json open_loop_curves(const std::vector<std::string>& conditions,
                                const std::vector<JobRecord>& jobs);

}  // namespace phri::server
