#include "phri/separability.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

#include "phri/rng.h"

namespace phri {
namespace {

MatrixD rows(std::initializer_list<std::initializer_list<double>> values) {
  MatrixD m(values.size(), values.begin()->size());
  Index i = 0;
  for (const auto& r : values) {
    Index j = 0;
    for (double v : r) m(i, j++) = v;
    ++i;
  }
  return m;
}

TEST(Silhouette, TwoClustersOnALine) {
  // A = {0, 1}, B = {4, 6}.
  //   0: a = 1, b = (4+6)/2 = 5,   s = 4/5
  //   1: a = 1, b = (3+5)/2 = 4,   s = 3/4
  //   4: a = 2, b = (4+3)/2 = 3.5, s = 1.5/3.5 = 3/7
  //   6: a = 2, b = (6+5)/2 = 5.5, s = 3.5/5.5 = 7/11
  auto s = silhouette_score(rows({{0}, {1}, {4}, {6}}), {0, 0, 1, 1});
  ASSERT_TRUE(s.ok()) << s.status().message();
  EXPECT_NEAR(*s, (0.8 + 0.75 + 3.0 / 7 + 7.0 / 11) / 4, 1e-15);
}

TEST(Silhouette, SingletonScoresZeroAndNearestOtherClusterCounts) {
  // (0,0), (0,1) labelled 7; (3,4) alone with label 2 scores 0.
  //   (0,0): a = 1, b = 5,   s = 0.8
  //   (0,1): a = 1, b = √18, s = (√18 − 1)/√18
  auto s = silhouette_score(rows({{0, 0}, {0, 1}, {3, 4}}), {7, 7, 2});
  ASSERT_TRUE(s.ok());
  const double r18 = std::sqrt(18.0);
  EXPECT_NEAR(*s, (0.8 + (r18 - 1) / r18 + 0.0) / 3, 1e-15);
  // Three clusters on a line: b is the nearest other cluster's mean distance.
  //   A = {0, 2}, B = {5}, C = {20, 21}. 0: a = 2, b = min(5, 20.5) = 5, s = 3/5;
  //   2: a = 2, b = min(3, 18.5) = 3, s = 1/3; 5: singleton, 0;
  //   20: a = 1, b = min(15, 19) = 15, s = 14/15; 21: a = 1, b = min(16, 20) = 16, s = 15/16.
  auto three = silhouette_score(rows({{0}, {2}, {5}, {20}, {21}}), {0, 0, 1, 2, 2});
  ASSERT_TRUE(three.ok());
  EXPECT_NEAR(*three, (0.6 + 1.0 / 3 + 0 + 14.0 / 15 + 15.0 / 16) / 5, 1e-15);
}

TEST(Silhouette, DuplicatePointsAndErrors) {
  // All points equal: a = b = 0 scores 0.
  auto same = silhouette_score(rows({{1, 1}, {1, 1}, {1, 1}, {1, 1}}), {0, 0, 1, 1});
  ASSERT_TRUE(same.ok());
  EXPECT_EQ(*same, 0.0);
  EXPECT_FALSE(silhouette_score(rows({{0}, {1}}), {0, 0}).ok());  // one label
  EXPECT_FALSE(silhouette_score(rows({{0}, {1}}), {0}).ok());     // sizes differ
  EXPECT_FALSE(silhouette_score(MatrixD(0, 3), {}).ok());
}

MatrixD gaussian_blobs(int per_label, int labels, double spread, uint64_t seed,
                       std::vector<int>& out_labels) {
  Rng rng(seed);
  MatrixD p(per_label * labels, 3);
  out_labels.clear();
  for (int l = 0; l < labels; ++l) {
    for (int i = 0; i < per_label; ++i) {
      const Index r = l * per_label + i;
      for (int d = 0; d < 3; ++d)
        p(r, d) = (d == l % 3 ? 4.0 * (l + 1) : 0.0) + spread * rng.normal();
      out_labels.push_back(l);
    }
  }
  return p;
}

TEST(Silhouette, SubsampleIsDeterministicAndClose) {
  std::vector<int> labels;
  const MatrixD p = gaussian_blobs(1000, 3, 1.0, 5, labels);
  SilhouetteOptions all;
  all.max_points = 3000;
  SilhouetteOptions sub;
  sub.max_points = 800;
  auto full = silhouette_score(p, labels, all);
  auto a = silhouette_score(p, labels, sub);
  auto b = silhouette_score(p, labels, sub);
  sub.seed = 1;
  auto c = silhouette_score(p, labels, sub);
  ASSERT_TRUE(full.ok() && a.ok() && b.ok() && c.ok());
  EXPECT_EQ(*a, *b);
  EXPECT_NE(*a, *c);
  EXPECT_NEAR(*a, *full, 0.03);
  EXPECT_NEAR(*c, *full, 0.03);
  EXPECT_GT(*full, 0.5);  // well separated
}

// The definition, pair by pair.
double naive_silhouette(const MatrixD& p, const std::vector<int>& labels) {
  std::map<int, int> size;
  for (int l : labels) ++size[l];
  double total = 0;
  for (Index i = 0; i < p.rows(); ++i) {
    std::map<int, double> sum;
    for (Index j = 0; j < p.rows(); ++j) {
      if (j != i) sum[labels[j]] += (p.row(i) - p.row(j)).norm();
    }
    if (size[labels[i]] < 2) continue;
    const double a = sum[labels[i]] / (size[labels[i]] - 1);
    double b = INFINITY;
    for (const auto& [l, n] : size) {
      if (l != labels[i]) b = std::min(b, sum[l] / n);
    }
    if (std::max(a, b) > 0) total += (b - a) / std::max(a, b);
  }
  return total / p.rows();
}

TEST(Silhouette, EqualsTheDefinitionWithLabelsInAnyOrder) {
  std::vector<int> labels;
  MatrixD p = gaussian_blobs(300, 4, 2.0, 9, labels);
  // Interleave the labels and add a singleton, so runs and first appearances are exercised.
  Rng rng(2);
  for (Index i = p.rows() - 1; i > 0; --i) {
    const Index j = static_cast<Index>(rng.below(static_cast<uint64_t>(i + 1)));
    p.row(i).swap(p.row(j));
    std::swap(labels[i], labels[j]);
  }
  labels[17] = 99;
  auto s = silhouette_score(p, labels);
  ASSERT_TRUE(s.ok());
  EXPECT_NEAR(*s, naive_silhouette(p, labels), 1e-12);
}

TEST(Silhouette, EveryPointCountsUpTo50000) {
  // Above the former 5000 default: no subsample by default, the same as asking for all.
  std::vector<int> labels;
  const MatrixD p = gaussian_blobs(2000, 3, 1.5, 6, labels);
  EXPECT_EQ(SilhouetteOptions{}.max_points, 50000);
  SilhouetteOptions all;
  all.max_points = static_cast<int>(p.rows());
  all.seed = 77;  // no subsample, so the seed plays no part
  auto by_default = silhouette_score(p, labels);
  auto explicitly = silhouette_score(p, labels, all);
  ASSERT_TRUE(by_default.ok() && explicitly.ok());
  EXPECT_EQ(*by_default, *explicitly);
}

TEST(Knn, HandCase) {
  // Training points on a line: 0, 1 (label 0), 2, 10, 11, 12 (label 1).
  const MatrixD train = rows({{0}, {1}, {2}, {10}, {11}, {12}});
  const std::vector<int> labels{0, 0, 1, 1, 1, 1};
  // k = 3. 0.5 → {0, 1, 2}: 0,0,1 → 0. 11 → {11, 10, 12} → 1.
  // 5 → 2 (d 3, label 1), 1 (d 4, label 0), then 0 and 10 both at d 5: index 0 comes first,
  // so the vote is 1,0,0 → 0.
  auto acc = knn_accuracy(train, labels, rows({{0.5}, {11}, {5}}), {0, 1, 0}, 3);
  ASSERT_TRUE(acc.ok()) << acc.status().message();
  EXPECT_EQ(*acc, 1.0);
  auto wrong = knn_accuracy(train, labels, rows({{0.5}, {11}, {5}}), {1, 1, 1}, 3);
  EXPECT_NEAR(*wrong, 1.0 / 3, 1e-15);
}

TEST(Knn, VoteTieGoesToTheNearest) {
  const MatrixD train = rows({{0}, {1}, {2}, {10}, {11}, {12}});
  const std::vector<int> labels{0, 0, 1, 1, 1, 1};
  // k = 2. 1.5: 1 and 2 both at 0.5, index 1 first → label 0 nearest; 1–1 tie → 0.
  // 1.6: 2 (0.4, label 1) then 1 (0.6, label 0); tie → 1.
  auto acc = knn_accuracy(train, labels, rows({{1.5}, {1.6}}), {0, 1}, 2);
  ASSERT_TRUE(acc.ok());
  EXPECT_EQ(*acc, 1.0);
  // Fewer training points than k: all of them vote (2 of label 3 against 1 of label 4).
  auto few = knn_accuracy(rows({{0}, {5}, {6}}), {4, 3, 3}, rows({{0}}), {3}, 5);
  EXPECT_EQ(*few, 1.0);
}

TEST(Knn, Errors) {
  const MatrixD train = rows({{0, 0}, {1, 1}});
  EXPECT_FALSE(knn_accuracy(train, {0}, train, {0, 1}).ok());
  EXPECT_FALSE(knn_accuracy(train, {0, 1}, rows({{0}}), {0}).ok());
  EXPECT_FALSE(knn_accuracy(train, {0, 1}, MatrixD(0, 2), {}).ok());
  EXPECT_FALSE(knn_accuracy(train, {0, 1}, train, {0, 1}, 0).ok());
}

// Brute force with the documented order and vote.
int brute_force_vote(const MatrixD& train, const std::vector<int>& labels, const double* q, int k) {
  std::vector<std::pair<double, Index>> all;
  for (Index i = 0; i < train.rows(); ++i) {
    double d = 0;
    for (Index c = 0; c < train.cols(); ++c) d += (train(i, c) - q[c]) * (train(i, c) - q[c]);
    all.emplace_back(d, i);
  }
  std::sort(all.begin(), all.end());
  all.resize(std::min<size_t>(k, all.size()));
  std::map<int, int> count;
  for (auto& n : all) ++count[labels[n.second]];
  int best = -1, best_count = 0;
  for (auto& n : all) {
    if (count[labels[n.second]] > best_count) {
      best = labels[n.second];
      best_count = count[labels[n.second]];
    }
  }
  return best;
}

TEST(Knn, TreeEqualsBruteForceWithManyTies) {
  // Integer coordinates in a small cube: many exactly equal distances, so the tie rules matter.
  Rng rng(3);
  MatrixD train(1000, 3), test(200, 3);
  std::vector<int> labels(1000), expected(200);
  for (Index i = 0; i < train.rows(); ++i) {
    for (int c = 0; c < 3; ++c) train(i, c) = static_cast<double>(rng.below(8));
    labels[i] = static_cast<int>(rng.below(4));
  }
  for (Index i = 0; i < test.rows(); ++i) {
    for (int c = 0; c < 3; ++c) test(i, c) = static_cast<double>(rng.below(8)) + 0.5 * (c == 0);
  }
  for (int k : {1, 5, 12}) {
    for (Index i = 0; i < test.rows(); ++i) {
      expected[i] = brute_force_vote(train, labels, test.data() + i * 3, k);
    }
    auto acc = knn_accuracy(train, labels, test, expected, k);
    ASSERT_TRUE(acc.ok());
    EXPECT_EQ(*acc, 1.0) << "k " << k;
  }
}

TEST(Knn, SeparatedBlobsAreRecognised) {
  std::vector<int> train_labels, test_labels;
  const MatrixD train = gaussian_blobs(3000, 4, 0.5, 1, train_labels);
  const MatrixD test = gaussian_blobs(500, 4, 0.5, 2, test_labels);
  auto acc = knn_accuracy(train, train_labels, test, test_labels);
  ASSERT_TRUE(acc.ok());
  EXPECT_GT(*acc, 0.99);
}

TEST(Knn, NeighboursNearestFirstAndVotes) {
  const MatrixD train = rows({{0}, {1}, {2}, {10}, {11}, {12}});
  auto n = nearest_neighbours(train, rows({{0.5}, {5}}), 3);
  ASSERT_TRUE(n.ok()) << n.status().message();
  EXPECT_EQ(n->k, 3);
  // 0.5 → 0, 1 (both 0.5: index order), 2; 5 → 2, 1, then 0 and 10 at 5: index 0.
  EXPECT_EQ(n->index, (std::vector<Index>{0, 1, 2, 2, 1, 0}));
  auto votes = knn_vote(*n, {0, 0, 1, 1, 1, 1});
  ASSERT_TRUE(votes.ok());
  EXPECT_EQ(*votes, (std::vector<int>{0, 0}));
  EXPECT_FALSE(knn_vote(*n, {0, 0}).ok());  // neighbour 2 has no label
  // Fewer training points than k: k is lowered.
  auto few = nearest_neighbours(rows({{0}, {5}}), rows({{1}}), 5);
  ASSERT_TRUE(few.ok());
  EXPECT_EQ(few->k, 2);
  EXPECT_EQ(few->index, (std::vector<Index>{0, 1}));
  EXPECT_FALSE(nearest_neighbours(train, MatrixD(0, 1), 3).ok());
  EXPECT_FALSE(nearest_neighbours(train, rows({{0, 0}}), 3).ok());
  EXPECT_FALSE(nearest_neighbours(train, train, 0).ok());
}

TEST(Majority, PerGroupVoteWithTiesToTheFirstPrediction) {
  // Group 7 (truth 1): predictions 0, 1, 1 → 1, right. Group 3 (truth 0): 2, 0, 0, 2 → tie,
  // 2 was predicted first → wrong. Group 5 (truth 2): 2 → right.
  const std::vector<int> predicted{0, 2, 1, 0, 1, 0, 2, 2};
  const std::vector<int> truth{1, 0, 1, 0, 1, 0, 0, 2};
  const std::vector<int> group{7, 3, 7, 3, 7, 3, 3, 5};
  auto acc = majority_accuracy(predicted, truth, group);
  ASSERT_TRUE(acc.ok()) << acc.status().message();
  EXPECT_EQ(acc->groups, 3);
  EXPECT_EQ(acc->correct, 2);
  EXPECT_FALSE(majority_accuracy({0, 1}, {0, 1}, {4, 4}).ok());  // one group, two labels
  EXPECT_FALSE(majority_accuracy({0}, {0, 1}, {4, 4}).ok());
  auto none = majority_accuracy({}, {}, {});
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none->groups, 0);
}

}  // namespace
}  // namespace phri
