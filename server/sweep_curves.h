// Learning curves of a sweep (SPEC §5): per condition and epoch, the mean and standard
// deviation over the jobs (seeds) that have reached that epoch of the validation MSEs and the
// training loss. Pure function.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "store.h"

namespace phri::server {

// {"conditions": [{condition, epochs: [...], n: [...], loss, action_mse, obs_mse, policy_mse:
// {mean: [...], std: [...]}}]} in the order of `conditions`. std is the sample standard deviation
// (n − 1; 0 for a single seed).
nlohmann::json learning_curves(const std::vector<std::string>& conditions,
                               const std::vector<JobEpochs>& jobs);

}  // namespace phri::server
