#include "phri/batch.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>

namespace phri {
namespace {

Dataset ragged_dataset() {
  Dataset d;
  d.obs_dim = 2;
  d.act_dim = 1;
  const int lengths[3] = {4, 2, 3};
  for (int i = 0; i < 3; ++i) {
    Trajectory t;
    t.split = "train";
    t.obs = MatrixD(lengths[i], 2);
    t.act = MatrixD(lengths[i], 1);
    for (int s = 0; s < lengths[i]; ++s) {
      t.obs(s, 0) = 10 * i + s;
      t.obs(s, 1) = -s;
      t.act(s, 0) = 100 + i;
    }
    d.trajectories.push_back(t);
  }
  d.normalization.obs_mean = VectorD::Constant(2, 1.0);
  d.normalization.obs_std = VectorD::Constant(2, 2.0);
  d.normalization.act_mean = VectorD::Constant(1, 100.0);
  d.normalization.act_std = VectorD::Constant(1, 0.5);
  return d;
}

// A trajectory longer than several windows reads, step by step, what was staged.
TEST(Batch, StepsAcrossWindowsAreTheStagedValues) {
  Dataset d;
  d.obs_dim = 3;
  d.act_dim = 2;
  const int lengths[2] = {3 * Batch::kWindow + 5, Batch::kWindow};
  Rng rng(3);
  for (int length : lengths) {
    Trajectory t;
    t.split = "train";
    t.obs = MatrixD(length, 3);
    t.act = MatrixD(length, 2);
    for (Index k = 0; k < t.obs.size(); ++k) t.obs.data()[k] = rng.normal();
    for (Index k = 0; k < t.act.size(); ++k) t.act.data()[k] = rng.normal();
    d.trajectories.push_back(t);
  }
  d.normalization = *compute_normalization(d);
  Result<JobData> data = stage_dataset(d, ::testing::TempDir());
  ASSERT_TRUE(data.ok()) << data.status().message();
  const Normalization& n = d.normalization;
  auto z = [](double x, double mean, double std) { return static_cast<float>((x - mean) / std); };
  Batch batch;
  const int rows[2] = {1, 0};
  batch.assign(*data, rows, 2);
  ASSERT_EQ(batch.steps(), lengths[0] - 1);
  MatrixF obs(2, 3), next(2, 3), act(2, 2);
  for (int t = 0; t < batch.steps(); ++t) {
    ASSERT_TRUE(batch.read_step(t, obs, next, act).ok()) << t;
    const Trajectory& long_one = d.trajectories[0];
    for (int k = 0; k < 3; ++k) {
      ASSERT_EQ(obs(1, k), z(long_one.obs(t, k), n.obs_mean[k], n.obs_std[k])) << t;
      ASSERT_EQ(next(1, k), z(long_one.obs(t + 1, k), n.obs_mean[k], n.obs_std[k])) << t;
      const Trajectory& short_one = d.trajectories[1];
      ASSERT_EQ(obs(0, k),
                t < lengths[1] ? z(short_one.obs(t, k), n.obs_mean[k], n.obs_std[k]) : 0.0f)
          << t;
    }
    for (int k = 0; k < 2; ++k) {
      ASSERT_EQ(act(1, k), z(long_one.act(t, k), n.act_mean[k], n.act_std[k])) << t;
    }
  }
  // Walking back to the start (a new batch over the same rows) reads the first window again.
  batch.assign(*data, rows, 2);
  ASSERT_TRUE(batch.read_step(0, obs, next, act).ok());
  EXPECT_EQ(obs(1, 0), z(d.trajectories[0].obs(0, 0), n.obs_mean[0], n.obs_std[0]));
}

TEST(Batch, ShuffleIsSeededPermutation) {
  std::vector<int> a(20), b(20);
  std::iota(a.begin(), a.end(), 0);
  std::iota(b.begin(), b.end(), 0);
  Rng ra(7), rb(7);
  shuffle_indices(a, ra);
  shuffle_indices(b, rb);
  EXPECT_EQ(a, b);
  std::vector<int> sorted = a;
  std::sort(sorted.begin(), sorted.end());
  std::vector<int> ident(20);
  std::iota(ident.begin(), ident.end(), 0);
  EXPECT_EQ(sorted, ident);
  EXPECT_NE(a, ident);
  Rng rc(8);
  std::vector<int> c = ident;
  shuffle_indices(c, rc);
  EXPECT_NE(a, c);
}

TEST(Batch, CutBatchesLastMayBeSmaller) {
  using P = std::vector<std::pair<int, int>>;
  EXPECT_EQ(cut_batches(10, 4), (P{{0, 4}, {4, 8}, {8, 10}}));
  EXPECT_EQ(cut_batches(8, 4), (P{{0, 4}, {4, 8}}));
  EXPECT_EQ(cut_batches(3, 44), (P{{0, 3}}));
  EXPECT_TRUE(cut_batches(0, 4).empty());
}

TEST(Batch, RaggedRowsGetZeroWeightPastTheirEnd) {
  Result<JobData> data = stage_dataset(ragged_dataset(), ::testing::TempDir());
  ASSERT_TRUE(data.ok()) << data.status().message();
  Batch batch;
  const int rows[3] = {2, 0, 1};
  batch.assign(*data, rows, 3);
  EXPECT_EQ(batch.size(), 3);
  EXPECT_EQ(batch.steps(), 3);
  EXPECT_EQ(batch.trajectory(0), 2);
  EXPECT_EQ(batch.active_count(0), 3);
  EXPECT_EQ(batch.active_count(1), 2);
  EXPECT_EQ(batch.active_count(2), 1);

  MatrixF obs(3, 2), next(3, 2), act(3, 1);
  VectorF w(3);
  ASSERT_TRUE(batch.read_step(2, obs, next, act).ok());
  EXPECT_FLOAT_EQ(obs(0, 0), (22.0f - 1.0f) / 2.0f);  // trajectory 2 step 2, its last
  EXPECT_FLOAT_EQ(next(0, 0), 0.0f);                  // trajectory 2 has 3 steps
  EXPECT_FLOAT_EQ(next(1, 0), (3.0f - 1.0f) / 2.0f);  // trajectory 0 step 3
  EXPECT_FLOAT_EQ(next(1, 1), (-3.0f - 1.0f) / 2.0f);
  EXPECT_FLOAT_EQ(obs(2, 1), 0.0f);  // trajectory 1 has 2 steps
  EXPECT_FLOAT_EQ(act(1, 0), (100.0f - 100.0f) / 0.5f);
  EXPECT_FLOAT_EQ(act(0, 0), (102.0f - 100.0f) / 0.5f);
  EXPECT_FLOAT_EQ(act(2, 0), 0.0f);

  batch.weights(0, w);
  EXPECT_FLOAT_EQ(w[0], 1.0f / 3.0f);
  batch.weights(1, w);
  EXPECT_FLOAT_EQ(w[0], 0.5f);
  EXPECT_FLOAT_EQ(w[1], 0.5f);
  EXPECT_FLOAT_EQ(w[2], 0.0f);
  batch.weights(2, w);
  EXPECT_FLOAT_EQ(w[0], 0.0f);
  EXPECT_FLOAT_EQ(w[1], 1.0f);
}

}  // namespace
}  // namespace phri
