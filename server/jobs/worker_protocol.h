// The JSON a worker and the server exchange (api/worker.cc, jobs/worker.cc): an epoch report and a
// job's result. Latent states travel as JSON numbers, which hold every float exactly, so that a
// job trained by a worker stores the same numbers as one trained in the server. Pure functions.
#pragma once

#include <nlohmann/json.hpp>

#include "phri/status.h"
#include "phri/trainer.h"

namespace phri::server {

// {"record": <epoch record>, "progress": 0…1}
nlohmann::json epoch_report_json(const EpochRecord& record, double progress);
// The record and *progress. InvalidArgument naming the field for anything malformed or out of
// range.
Result<EpochRecord> epoch_report_from_json(const nlohmann::json& j, double* progress);

// {"test": <split metrics>, "best_epoch": n, "best_test": <split metrics>,
//  "latents": [{"trajectory", "split", "labels", "states": [[…], …]}]}
nlohmann::json result_json(const TrainOutcome& outcome);
// The test metrics, the best epoch's (optional, both or neither) and latents (epochs stay
// empty). InvalidArgument naming the field.
Result<TrainOutcome> result_from_json(const nlohmann::json& j);

}  // namespace phri::server
