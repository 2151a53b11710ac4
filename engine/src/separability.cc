#include "phri/separability.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <queue>
#include <utility>

#include "phri/rng.h"

namespace phri {
namespace {

double squared_distance(const double* a, const double* b, Index dim) {
  double s = 0;
  for (Index d = 0; d < dim; ++d) s += (a[d] - b[d]) * (a[d] - b[d]);
  return s;
}

// Rows scored by the silhouette: all of them, or max_points drawn without replacement.
std::vector<Index> scored_rows(Index count, const SilhouetteOptions& options) {
  std::vector<Index> rows(count);
  std::iota(rows.begin(), rows.end(), Index{0});
  if (count <= options.max_points) return rows;
  Rng rng(options.seed);
  const Index m = options.max_points;
  for (Index i = 0; i < m; ++i) {
    const Index j = i + static_cast<Index>(rng.below(static_cast<uint64_t>(count - i)));
    std::swap(rows[i], rows[j]);
  }
  rows.resize(m);
  std::sort(rows.begin(), rows.end());
  return rows;
}

// A neighbour candidate, ordered by (squared distance, training index).
using Neighbour = std::pair<double, Index>;

// Exact k-nearest-neighbour search over fixed points: a k-d tree split at the median of the
// widest coordinate, leaves of up to kLeaf points.
class KdTree {
 public:
  KdTree(const MatrixD& points) : points_(points), order_(points.rows()) {
    std::iota(order_.begin(), order_.end(), Index{0});
    build(0, static_cast<Index>(order_.size()));
  }

  // The k nearest points to q, nearest first.
  void nearest(const double* q, int k, std::vector<Neighbour>& out) const {
    std::priority_queue<Neighbour> heap;  // the worst of the best k on top
    search(0, q, k, heap);
    out.resize(heap.size());
    for (size_t i = out.size(); i-- > 0;) {
      out[i] = heap.top();
      heap.pop();
    }
  }

 private:
  static constexpr Index kLeaf = 8;
  struct Node {
    Index begin, end;
    Index dim = -1;  // −1 for a leaf
    double split = 0;
    int left = -1, right = -1;
  };

  const double* row(Index i) const { return points_.data() + i * points_.cols(); }

  int build(Index begin, Index end) {
    const int id = static_cast<int>(nodes_.size());
    nodes_.push_back({begin, end});
    if (end - begin <= kLeaf) return id;
    Index widest = 0;
    double widest_spread = -1;
    for (Index d = 0; d < points_.cols(); ++d) {
      double lo = row(order_[begin])[d], hi = lo;
      for (Index i = begin; i < end; ++i) {
        lo = std::min(lo, row(order_[i])[d]);
        hi = std::max(hi, row(order_[i])[d]);
      }
      if (hi - lo > widest_spread) {
        widest_spread = hi - lo;
        widest = d;
      }
    }
    const Index mid = begin + (end - begin) / 2;
    std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                     [&](Index a, Index b) { return row(a)[widest] < row(b)[widest]; });
    // Points before mid are ≤ split, from mid on ≥ split.
    nodes_[id].dim = widest;
    nodes_[id].split = row(order_[mid])[widest];
    const int left = build(begin, mid);
    const int right = build(mid, end);
    nodes_[id].left = left;
    nodes_[id].right = right;
    return id;
  }

  void search(int id, const double* q, int k, std::priority_queue<Neighbour>& heap) const {
    const Node& node = nodes_[id];
    if (node.dim < 0) {
      for (Index i = node.begin; i < node.end; ++i) {
        const Neighbour c{squared_distance(q, row(order_[i]), points_.cols()), order_[i]};
        if (static_cast<int>(heap.size()) < k) {
          heap.push(c);
        } else if (c < heap.top()) {
          heap.pop();
          heap.push(c);
        }
      }
      return;
    }
    const double diff = q[node.dim] - node.split;
    const int near = diff < 0 ? node.left : node.right;
    const int far = diff < 0 ? node.right : node.left;
    search(near, q, k, heap);
    // ≤, not <: a point at exactly the k-th distance with a smaller index may lie beyond.
    if (static_cast<int>(heap.size()) < k || diff * diff <= heap.top().first) {
      search(far, q, k, heap);
    }
  }

  const MatrixD& points_;
  std::vector<Index> order_;
  std::vector<Node> nodes_;
};

// The majority label of neighbours sorted nearest first; a tie goes to the label seen first.
int vote(const std::vector<Neighbour>& neighbours, const std::vector<int>& labels) {
  std::map<int, int> count;
  for (const Neighbour& n : neighbours) ++count[labels[n.second]];
  int best = labels[neighbours.front().second], best_count = 0;
  for (const Neighbour& n : neighbours) {
    const int label = labels[n.second];
    if (count[label] > best_count) {
      best = label;
      best_count = count[label];
    }
  }
  return best;
}

}  // namespace

Result<double> silhouette_score(const MatrixD& points, const std::vector<int>& labels,
                                const SilhouetteOptions& options) {
  if (points.rows() != static_cast<Index>(labels.size())) {
    return Status::InvalidArgument("silhouette: one label per point");
  }
  if (points.rows() == 0) return Status::InvalidArgument("silhouette: no points");
  if (options.max_points < 2) return Status::InvalidArgument("silhouette: max_points < 2");
  const std::vector<Index> rows = scored_rows(points.rows(), options);
  const Index m = static_cast<Index>(rows.size()), dim = points.cols();

  // Compact label ids of the scored points.
  std::map<int, int> ids;
  std::vector<int> label(m);
  for (Index i = 0; i < m; ++i) {
    label[i] = ids.emplace(labels[rows[i]], static_cast<int>(ids.size())).first->second;
  }
  const int num_labels = static_cast<int>(ids.size());
  if (num_labels < 2) return Status::InvalidArgument("silhouette: needs at least 2 labels");
  std::vector<int> size(num_labels, 0);
  for (int l : label) ++size[l];

  // sums(i, l): total distance from point i to the points of label l; each pair once.
  MatrixD sums = MatrixD::Zero(m, num_labels);
  for (Index i = 0; i < m; ++i) {
    const double* pi = points.data() + rows[i] * dim;
    for (Index j = i + 1; j < m; ++j) {
      const double d = std::sqrt(squared_distance(pi, points.data() + rows[j] * dim, dim));
      sums(i, label[j]) += d;
      sums(j, label[i]) += d;
    }
  }
  double total = 0;
  for (Index i = 0; i < m; ++i) {
    const int own = label[i];
    if (size[own] < 2) continue;  // alone in its label: 0
    const double a = sums(i, own) / (size[own] - 1);
    double b = INFINITY;
    for (int l = 0; l < num_labels; ++l) {
      if (l != own) b = std::min(b, sums(i, l) / size[l]);
    }
    const double scale = std::max(a, b);
    if (scale > 0) total += (b - a) / scale;
  }
  return total / m;
}

Result<double> knn_accuracy(const MatrixD& train, const std::vector<int>& train_labels,
                            const MatrixD& test, const std::vector<int>& test_labels, int k) {
  if (train.rows() != static_cast<Index>(train_labels.size()) ||
      test.rows() != static_cast<Index>(test_labels.size())) {
    return Status::InvalidArgument("knn: one label per point");
  }
  if (train.rows() == 0 || test.rows() == 0) return Status::InvalidArgument("knn: no points");
  if (train.cols() != test.cols()) {
    return Status::InvalidArgument("knn: training and test points differ in dimension");
  }
  if (k < 1) return Status::InvalidArgument("knn: k must be at least 1");
  const KdTree tree(train);
  std::vector<Neighbour> neighbours;
  Index correct = 0;
  for (Index i = 0; i < test.rows(); ++i) {
    tree.nearest(test.data() + i * test.cols(), k, neighbours);
    correct += vote(neighbours, train_labels) == test_labels[i];
  }
  return static_cast<double>(correct) / test.rows();
}

}  // namespace phri
