// A job's separability from its latents: the per-point and per-trajectory k-NN votes, the
// silhouette on every test point, and the JSON the store keeps (including the older records
// of a plain accuracy per factor, which ask to be scored again).
#include "analysis/latent_separability.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>

#include "phri/rng.h"

namespace phri::server {
namespace {

using nlohmann::json;

// A trajectory of `steps` points around (centre, 0, 0), the last `off` of them around
// (other, 0, 0).
LatentTrajectory trajectory(int index, const std::string& split, const std::string& motion,
                            const std::string& arm, double centre, double other, int steps, int off,
                            Rng& rng) {
  LatentTrajectory l;
  l.trajectory = index;
  l.split = split;
  l.labels = {{"motion", motion}, {"arm", arm}};
  l.states.resize(steps, 3);
  for (int t = 0; t < steps; ++t) {
    l.states(t, 0) = static_cast<float>((t < steps - off ? centre : other) + 0.1 * rng.normal());
    l.states(t, 1) = static_cast<float>(0.1 * rng.normal());
    l.states(t, 2) = static_cast<float>(0.1 * rng.normal());
  }
  return l;
}

TEST(LatentSeparability, TrajectoriesVoteByTheMajorityOfTheirPoints) {
  // Motion "a" lives near 0, "b" near 10; arm is not encoded at all.
  Rng rng(1);
  std::vector<LatentTrajectory> latents;
  for (int i = 0; i < 8; ++i) {
    latents.push_back(trajectory(i, "train", i % 2 ? "b" : "a", i < 4 ? "left" : "right",
                                 i % 2 ? 10 : 0, 0, 40, 0, rng));
  }
  // Test: an "a" trajectory whose last 15 of 40 points sit among the "b" points is still
  // voted "a" (25 against 15); a "b" trajectory with 25 of 40 points near "a" is voted "a".
  latents.push_back(trajectory(8, "test", "a", "left", 0, 10, 40, 15, rng));
  latents.push_back(trajectory(9, "test", "a", "right", 0, 0, 40, 0, rng));
  latents.push_back(trajectory(10, "test", "b", "left", 10, 0, 40, 25, rng));
  latents.push_back(trajectory(11, "test", "b", "right", 10, 10, 40, 0, rng));
  latents.push_back(trajectory(12, "val", "b", "right", 10, 10, 40, 0, rng));  // not scored

  const LatentSeparability s = score_latents(latents);
  EXPECT_TRUE(s.current);
  ASSERT_TRUE(s.silhouette.has_value());
  ASSERT_EQ(s.knn.size(), 2u);
  const KnnScore& motion = s.knn.at("motion");
  EXPECT_NEAR(motion.point_accuracy, (25.0 + 40 + 15 + 40) / 160, 1e-12);
  EXPECT_EQ(motion.trajectories, 4);
  EXPECT_EQ(motion.correct, 3);
  EXPECT_EQ(s.knn.at("arm").trajectories, 4);
}

TEST(LatentSeparability, JsonRoundTripAndOlderRecords) {
  const std::map<std::string, KnnScore> knn = {{"motion", {0.75, 24, 20}}, {"arm", {0.5, 24, 9}}};
  const json stored = knn_to_json(knn);
  EXPECT_EQ(stored["motion"],
            (json{{"point_accuracy", 0.75}, {"trajectories", 24}, {"correct", 20}}));
  bool current = true;
  const std::map<std::string, KnnScore> back = knn_from_json(stored, &current);
  EXPECT_TRUE(current);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back.at("arm").point_accuracy, 0.5);
  EXPECT_EQ(back.at("arm").trajectories, 24);
  EXPECT_EQ(back.at("arm").correct, 9);

  // The older record: the point accuracy alone.
  const std::map<std::string, KnnScore> old =
      knn_from_json(json{{"motion", 0.4}, {"arm", "junk"}}, &current);
  EXPECT_FALSE(current);
  ASSERT_EQ(old.size(), 1u);
  EXPECT_EQ(old.at("motion").point_accuracy, 0.4);
  EXPECT_EQ(old.at("motion").trajectories, 0);
  current = true;
  EXPECT_TRUE(knn_from_json(json::array(), &current).empty());
  EXPECT_TRUE(current);
}

TEST(LatentSeparability, DefaultDatasetSizeTakesSeconds) {
  // The default simulated dataset: 88 training and 24 test trajectories of 899 steps, 8 label
  // tuples. Every one of the 21,576 test points enters the silhouette.
  Rng rng(3);
  std::vector<LatentTrajectory> latents;
  const char* motions[] = {"rotation", "swinging"};
  const char* arms[] = {"left", "right"};
  for (int i = 0; i < 112; ++i) {
    const int tuple = i % 8;
    LatentTrajectory l = trajectory(i, i < 88 ? "train" : "test", motions[tuple % 2],
                                    arms[(tuple / 2) % 2], tuple, tuple, 899, 0, rng);
    l.labels["speed"] = tuple < 4 ? "slow" : "fast";
    latents.push_back(std::move(l));
  }
  const auto start = std::chrono::steady_clock::now();
  const LatentSeparability s = score_latents(latents);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_TRUE(s.silhouette.has_value());
  EXPECT_EQ(s.knn.at("speed").trajectories, 24);
  EXPECT_EQ(s.knn.at("motion").correct, 24);
  RecordProperty("seconds", std::to_string(seconds));
  std::printf("score_latents on the default dataset size: %.2f s\n", seconds);
  EXPECT_LT(seconds, 30.0);  // generous: a loaded two-core machine, or a sanitizer build
}

}  // namespace
}  // namespace phri::server
