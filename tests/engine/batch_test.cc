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

TEST(Batch, NormalizeIsZScoreInFloat) {
  NormalizedData n = normalize(ragged_dataset());
  ASSERT_EQ(n.obs.size(), 3u);
  EXPECT_EQ(n.obs_dim, 2);
  EXPECT_EQ(n.act_dim, 1);
  EXPECT_FLOAT_EQ(n.obs[2](1, 0), (21.0f - 1.0f) / 2.0f);
  EXPECT_FLOAT_EQ(n.obs[2](1, 1), (-1.0f - 1.0f) / 2.0f);
  EXPECT_FLOAT_EQ(n.act[1](0, 0), 2.0f);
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
  NormalizedData n = normalize(ragged_dataset());
  Batch batch;
  const int rows[3] = {2, 0, 1};
  batch.assign(n, rows, 3);
  EXPECT_EQ(batch.size(), 3);
  EXPECT_EQ(batch.steps(), 3);
  EXPECT_EQ(batch.trajectory(0), 2);
  EXPECT_EQ(batch.active_count(0), 3);
  EXPECT_EQ(batch.active_count(1), 2);
  EXPECT_EQ(batch.active_count(2), 1);

  MatrixF obs(3, 2), act(3, 1);
  VectorF w(3);
  batch.observations(3, obs);
  batch.actions(3, act);
  EXPECT_FLOAT_EQ(obs(0, 0), 0.0f);                  // trajectory 2 has 3 steps
  EXPECT_FLOAT_EQ(obs(1, 0), (3.0f - 1.0f) / 2.0f);  // trajectory 0 step 3
  EXPECT_FLOAT_EQ(obs(2, 1), 0.0f);
  EXPECT_FLOAT_EQ(act(1, 0), 0.0f);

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
