// Separability of one job's latent space (SPEC §5): the silhouette score of all its
// test-trajectory points by their label tuple (the dataset's 8 conditions for the rope task)
// and, per label key (motion, arm, speed), a k-NN (k = 5) fitted on its training-trajectory
// points and scored on its test-trajectory points: per point, and per test trajectory by the
// majority of its points' votes. Glue from latents to the engine's separability functions, and
// the JSON the store keeps of it; pure functions.
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "phri/trainer.h"

namespace phri::server {

// One label key's k-NN scores.
struct KnnScore {
  double point_accuracy = 0;  // fraction of test points whose vote is their label
  int trajectories = 0;       // test trajectories, each voting by the majority of its points
  int correct = 0;            // trajectories whose majority is their label
};

struct LatentSeparability {
  std::optional<double> silhouette;     // nullopt: fewer than 2 label tuples among test points
  std::map<std::string, KnnScore> knn;  // per label key every trajectory has; missing: no data
  // False for what was recorded before the per-trajectory vote and the silhouette on every
  // point (a plain accuracy per key): such a record is to be scored again.
  bool current = true;
};

LatentSeparability score_latents(const std::vector<LatentTrajectory>& latents);

// The knn map as the store keeps it: {"motion": {"point_accuracy", "trajectories",
// "correct"}, …}.
nlohmann::json knn_to_json(const std::map<std::string, KnnScore>& knn);
// The inverse; a key holding a plain number (the older record of the point accuracy alone)
// gives that accuracy with no trajectories and clears *current. Values of another shape are
// left out.
std::map<std::string, KnnScore> knn_from_json(const nlohmann::json& knn, bool* current);

}  // namespace phri::server
