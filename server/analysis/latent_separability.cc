#include "analysis/latent_separability.h"

#include <functional>
#include <set>

#include "phri/separability.h"

namespace phri::server {

using nlohmann::json;

namespace {

// The points of one split, one row per step, with the index of their trajectory.
struct Points {
  MatrixD states;
  std::vector<const LatentTrajectory*> owner;  // per row
  std::vector<int> trajectory;                 // per row, the owner's index in the dataset
};

Points gather(const std::vector<LatentTrajectory>& latents, const std::string& split) {
  Index rows = 0, dim = 0;
  for (const LatentTrajectory& l : latents) {
    if (l.split != split) continue;
    rows += l.states.rows();
    dim = l.states.cols();
  }
  Points p;
  p.states.resize(rows, dim);
  Index r = 0;
  for (const LatentTrajectory& l : latents) {
    if (l.split != split) continue;
    p.states.middleRows(r, l.states.rows()) = l.states.cast<double>();
    for (Index t = 0; t < l.states.rows(); ++t) {
      p.owner.push_back(&l);
      p.trajectory.push_back(l.trajectory);
    }
    r += l.states.rows();
  }
  return p;
}

// Small integer ids of a label value per row, consistent across calls with the same map.
std::vector<int> ids(const Points& p,
                     const std::function<std::string(const LatentTrajectory&)>& key,
                     std::map<std::string, int>& known) {
  std::vector<int> out;
  out.reserve(p.owner.size());
  for (const LatentTrajectory* l : p.owner) {
    auto [it, added] = known.emplace(key(*l), static_cast<int>(known.size()));
    out.push_back(it->second);
  }
  return out;
}

// One key's scores from the shared neighbours: per point, and per trajectory by majority.
std::optional<KnnScore> knn_score(const Neighbours& neighbours, const std::vector<int>& train_ids,
                                  const std::vector<int>& test_ids, const Points& test) {
  Result<std::vector<int>> votes = knn_vote(neighbours, train_ids);
  if (!votes.ok()) return std::nullopt;
  Result<GroupAccuracy> by_trajectory = majority_accuracy(*votes, test_ids, test.trajectory);
  if (!by_trajectory.ok()) return std::nullopt;
  size_t correct = 0;
  for (size_t i = 0; i < votes->size(); ++i) correct += (*votes)[i] == test_ids[i];
  KnnScore s;
  s.point_accuracy = static_cast<double>(correct) / static_cast<double>(votes->size());
  s.trajectories = static_cast<int>(by_trajectory->groups);
  s.correct = static_cast<int>(by_trajectory->correct);
  return s;
}

}  // namespace

LatentSeparability score_latents(const std::vector<LatentTrajectory>& latents) {
  LatentSeparability out;
  const Points test = gather(latents, "test");
  const Points train = gather(latents, "train");
  if (test.owner.empty()) return out;

  // Label keys every trajectory carries.
  std::set<std::string> keys;
  bool first = true;
  for (const LatentTrajectory& l : latents) {
    std::set<std::string> mine;
    for (const auto& [k, v] : l.labels) mine.insert(k);
    if (first) {
      keys = mine;
      first = false;
    } else {
      std::set<std::string> both;
      for (const std::string& k : keys) {
        if (mine.count(k)) both.insert(k);
      }
      keys = both;
    }
  }

  std::map<std::string, int> tuples;
  const std::vector<int> by_tuple = ids(
      test,
      [&keys](const LatentTrajectory& l) {
        std::string s;
        for (const std::string& k : keys) s += l.labels.at(k) + "\x1f";
        return s;
      },
      tuples);
  if (tuples.size() >= 2) {
    Result<double> s = silhouette_score(test.states, by_tuple);
    if (s.ok()) out.silhouette = *s;
  }
  if (train.owner.empty()) return out;
  // The neighbours are the same for every key; only the labels differ.
  Result<Neighbours> neighbours = nearest_neighbours(train.states, test.states, 5);
  if (!neighbours.ok()) return out;
  for (const std::string& k : keys) {
    std::map<std::string, int> values;
    const auto value = [&k](const LatentTrajectory& l) { return l.labels.at(k); };
    const std::vector<int> train_ids = ids(train, value, values);
    const std::vector<int> test_ids = ids(test, value, values);
    if (std::optional<KnnScore> score = knn_score(*neighbours, train_ids, test_ids, test)) {
      out.knn[k] = *score;
    }
  }
  return out;
}

}  // namespace phri::server
