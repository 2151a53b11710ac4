// How well labels separate latent points (docs/metrics.md, beyond the paper's pictures): the
// silhouette score of points by their labels, and the accuracy of a k-nearest-neighbour vote fitted
// on one point set and scored on another, per point or per group of points by majority. Euclidean
// distances throughout; points are the rows of a [count, dim] matrix and labels are small integers
// chosen by the caller. Pure functions, deterministic, safe to call from several threads.
#pragma once

#include <cstdint>
#include <vector>

#include "phri/status.h"
#include "phri/tensor.h"

namespace phri {

struct SilhouetteOptions {
  // Silhouette costs O(count²): above this many points, a subset of exactly max_points is drawn
  // without replacement (partial Fisher-Yates with Rng(seed)), the same subset for the same
  // count and seed, and the score is that of the subset. Up to this many, every point counts.
  int max_points = 50000;
  uint64_t seed = 0;
};

// Mean over points of s(i) = (b − a) / max(a, b), where a is the mean distance to the other
// points of the same label and b the smallest mean distance to the points of another label; a
// point alone in its label (within the scored points) scores 0, as does a point with
// a = b = 0. InvalidArgument when sizes differ, there are no points, or fewer than 2 labels.
// All pairs, in parallel over points (TBB) with each point's sums in a fixed order, so the
// score does not depend on the thread count; 20,000 points in 3-D take well under a second on a
// few cores.
Result<double> silhouette_score(const MatrixD& points, const std::vector<int>& labels,
                                const SilhouetteOptions& options = {});

// Fraction of test points whose label equals the vote of their k nearest training points.
// Neighbours are ordered by (distance, training index), so equal distances go to the earlier
// training point; the vote is the most frequent label among the k, and a tie between labels
// goes to the one whose member comes first in that order (the nearest). With fewer than k
// training points all of them vote. Exact search through a k-d tree, so 10^5 training and
// 10^4 test points in 3-D take well under a second without subsampling. InvalidArgument when
// sizes or dimensions differ, a set is empty, or k < 1.
Result<double> knn_accuracy(const MatrixD& train, const std::vector<int>& train_labels,
                            const MatrixD& test, const std::vector<int>& test_labels, int k = 5);

// The k nearest training points of every test point, by the order of knn_accuracy (distance,
// then training index), nearest first: index[i·k + r] for test point i and rank r, with k
// lowered to train.rows() when there are fewer training points. Queries run in parallel (TBB),
// each writing its own slots. InvalidArgument when dimensions differ, a set is empty, or k < 1.
struct Neighbours {
  int k = 0;
  std::vector<Index> index;
};
Result<Neighbours> nearest_neighbours(const MatrixD& train, const MatrixD& test, int k = 5);

// Each test point's vote among its neighbours' labels, as in knn_accuracy. InvalidArgument when
// a neighbour has no label.
Result<std::vector<int>> knn_vote(const Neighbours& neighbours,
                                  const std::vector<int>& train_labels);

// The vote per group of points (e.g. the points of one trajectory): the label predicted most
// often among the group's points, a tie going to the tied label predicted first (in point
// order); a group is correct when that label is its true label. InvalidArgument when sizes
// differ or a group's points disagree on their true label.
struct GroupAccuracy {
  int64_t groups = 0;
  int64_t correct = 0;
};
Result<GroupAccuracy> majority_accuracy(const std::vector<int>& predicted,
                                        const std::vector<int>& truth,
                                        const std::vector<int>& group);

}  // namespace phri
