// Separability of one job's latent space (SPEC §5): the silhouette score of its test-trajectory
// points by their label tuple (the dataset's 8 conditions for the rope task) and, per label key
// (motion, arm, speed), the accuracy of a k-NN (k = 5) fitted on its training-trajectory points
// and scored on its test-trajectory points. Glue from latents to the engine's
// silhouette_score and knn_accuracy; pure function.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "phri/trainer.h"

namespace phri::server {

struct LatentSeparability {
  std::optional<double> silhouette;   // nullopt: fewer than 2 label tuples among test points
  std::map<std::string, double> knn;  // per label key every trajectory has; missing: no data
};

LatentSeparability score_latents(const std::vector<LatentTrajectory>& latents);

}  // namespace phri::server
