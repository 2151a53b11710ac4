// The JSON shapes of the API's resources (docs/api.md): datasets, sweeps and jobs, with
// times as ISO 8601 UTC strings (metrics and epochs use the engine's to_json). Pure functions.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "phri/rope_simulator.h"
#include "phri/trainer.h"
#include "store/store.h"

namespace phri::server {

// "2026-12-13T22:07:45.123Z"; null for nullopt.
nlohmann::json iso_time(const std::optional<double>& unix_seconds);

nlohmann::json to_json(const DatasetRecord& dataset);
// A simulated dataset's record of what made it: {"seed", "per_condition": [train, val, test],
// "steps", "stance"}.
nlohmann::json to_json(const SimulationOptions& options);
// now: for the ETA. jobs: the job ids, included when given.
nlohmann::json to_json(const SweepRecord& sweep, double now,
                       const std::vector<int64_t>* jobs = nullptr);
nlohmann::json to_json(const JobRecord& job);
nlohmann::json to_json(const JobCounts& counts);

// Seconds until the sweep's jobs are all final at the rate it has trained so far; nullopt while
// no rate is known, 0 once every job is final.
std::optional<double> eta_seconds(const SweepRecord& sweep, double now);

}  // namespace phri::server
