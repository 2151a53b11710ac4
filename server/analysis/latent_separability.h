// Separability of one job's latent space (docs/metrics.md): the silhouette score of all its
// test-trajectory points by their label tuple (the dataset's 8 conditions for the rope task) and,
// per label key (motion, arm, speed), a k-NN (k = 5) fitted on its training-trajectory points and
// scored on its test-trajectory points: per point, and per test trajectory by the majority of its
// points' votes. Glue from latents to the engine's separability functions; the record it gives and
// its JSON are the store's (store/records.h). Pure functions.
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "phri/trainer.h"
#include "store/records.h"

namespace phri::server {

LatentSeparability score_latents(const std::vector<LatentTrajectory>& latents);

}  // namespace phri::server
