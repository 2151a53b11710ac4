#include "phri/separability.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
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

namespace {

// The scored points grouped by label: coordinates column by column (coords(j, d), j in label
// order, so each label's points are one contiguous run), and the run of each label.
struct ByLabel {
  Eigen::ArrayXXd coords;
  std::vector<int> label;         // per sorted point, compact id 0 … labels−1
  std::vector<Index> begin, end;  // per label id, its run [begin, end)
};

ByLabel group_by_label(const MatrixD& points, const std::vector<int>& labels,
                       const std::vector<Index>& rows) {
  std::map<int, int> ids;  // label → compact id, by first appearance among the rows
  for (Index r : rows) ids.emplace(labels[r], static_cast<int>(ids.size()));
  std::vector<Index> sorted = rows;
  std::stable_sort(sorted.begin(), sorted.end(),
                   [&](Index a, Index b) { return ids[labels[a]] < ids[labels[b]]; });
  ByLabel g;
  const Index m = static_cast<Index>(sorted.size());
  g.coords.resize(m, points.cols());
  g.label.resize(m);
  g.begin.assign(ids.size(), 0);
  g.end.assign(ids.size(), 0);
  for (Index j = 0; j < m; ++j) {
    g.coords.row(j) = points.row(sorted[j]).array();
    const int id = ids[labels[sorted[j]]];
    g.label[j] = id;
    if (j == 0 || g.label[j - 1] != id) g.begin[id] = j;
    g.end[id] = j + 1;
  }
  return g;
}

// s(i) of sorted point i: its summed distances to each label's run, each sum in a fixed order.
double point_silhouette(const ByLabel& g, Index i, Eigen::ArrayXd& squared) {
  const int labels = static_cast<int>(g.begin.size()), own = g.label[i];
  const Index own_size = g.end[own] - g.begin[own];
  if (own_size < 2) return 0.0;  // alone in its label
  double a = 0, b = INFINITY;
  squared.setZero(g.coords.rows());
  for (Index d = 0; d < g.coords.cols(); ++d)
    squared += (g.coords.col(d) - g.coords(i, d)).square();
  for (int l = 0; l < labels; ++l) {
    const Index size = g.end[l] - g.begin[l];
    const double sum = squared.segment(g.begin[l], size).sqrt().sum();
    if (l == own) {
      a = sum / (size - 1);
    } else {
      b = std::min(b, sum / size);
    }
  }
  const double scale = std::max(a, b);
  return scale > 0 ? (b - a) / scale : 0.0;
}

}  // namespace

Result<double> silhouette_score(const MatrixD& points, const std::vector<int>& labels,
                                const SilhouetteOptions& options) {
  if (points.rows() != static_cast<Index>(labels.size())) {
    return Status::InvalidArgument("silhouette: one label per point");
  }
  if (points.rows() == 0) return Status::InvalidArgument("silhouette: no points");
  if (options.max_points < 2) return Status::InvalidArgument("silhouette: max_points < 2");
  const ByLabel g = group_by_label(points, labels, scored_rows(points.rows(), options));
  if (g.begin.size() < 2) return Status::InvalidArgument("silhouette: needs at least 2 labels");
  const Index m = g.coords.rows();
  std::vector<double> s(m);
  tbb::parallel_for(tbb::blocked_range<Index>(0, m, 64), [&](const tbb::blocked_range<Index>& r) {
    Eigen::ArrayXd squared(m);
    for (Index i = r.begin(); i < r.end(); ++i) s[i] = point_silhouette(g, i, squared);
  });
  double total = 0;
  for (double v : s) total += v;
  return total / m;
}

namespace {

Status check_knn_inputs(const MatrixD& train, const MatrixD& test, int k) {
  if (train.rows() == 0 || test.rows() == 0) return Status::InvalidArgument("knn: no points");
  if (train.cols() != test.cols()) {
    return Status::InvalidArgument("knn: training and test points differ in dimension");
  }
  if (k < 1) return Status::InvalidArgument("knn: k must be at least 1");
  return Status::Ok();
}

}  // namespace

Result<Neighbours> nearest_neighbours(const MatrixD& train, const MatrixD& test, int k) {
  if (Status s = check_knn_inputs(train, test, k); !s.ok()) return s;
  Neighbours out;
  out.k = static_cast<int>(std::min<Index>(k, train.rows()));
  out.index.resize(static_cast<size_t>(test.rows()) * out.k);
  const KdTree tree(train);
  tbb::parallel_for(tbb::blocked_range<Index>(0, test.rows(), 256),
                    [&](const tbb::blocked_range<Index>& r) {
                      std::vector<Neighbour> found;
                      for (Index i = r.begin(); i < r.end(); ++i) {
                        tree.nearest(test.data() + i * test.cols(), out.k, found);
                        for (int j = 0; j < out.k; ++j) out.index[i * out.k + j] = found[j].second;
                      }
                    });
  return out;
}

Result<std::vector<int>> knn_vote(const Neighbours& neighbours,
                                  const std::vector<int>& train_labels) {
  if (neighbours.k < 1) return Status::InvalidArgument("knn: no neighbours");
  const size_t points = neighbours.index.size() / neighbours.k;
  std::vector<int> votes(points);
  std::vector<Neighbour> ranked(neighbours.k);
  for (size_t i = 0; i < points; ++i) {
    for (int j = 0; j < neighbours.k; ++j) {
      const Index n = neighbours.index[i * neighbours.k + j];
      if (n < 0 || n >= static_cast<Index>(train_labels.size())) {
        return Status::InvalidArgument("knn: a neighbour without a label");
      }
      ranked[j] = {0.0, n};
    }
    votes[i] = vote(ranked, train_labels);
  }
  return votes;
}

Result<double> knn_accuracy(const MatrixD& train, const std::vector<int>& train_labels,
                            const MatrixD& test, const std::vector<int>& test_labels, int k) {
  if (train.rows() != static_cast<Index>(train_labels.size()) ||
      test.rows() != static_cast<Index>(test_labels.size())) {
    return Status::InvalidArgument("knn: one label per point");
  }
  Result<Neighbours> neighbours = nearest_neighbours(train, test, k);
  if (!neighbours.ok()) return neighbours.status();
  Result<std::vector<int>> votes = knn_vote(*neighbours, train_labels);
  if (!votes.ok()) return votes.status();
  Index correct = 0;
  for (Index i = 0; i < test.rows(); ++i) correct += (*votes)[i] == test_labels[i];
  return static_cast<double>(correct) / test.rows();
}

Result<GroupAccuracy> majority_accuracy(const std::vector<int>& predicted,
                                        const std::vector<int>& truth,
                                        const std::vector<int>& group) {
  if (predicted.size() != truth.size() || predicted.size() != group.size()) {
    return Status::InvalidArgument("majority: one prediction, label and group per point");
  }
  struct Tally {
    int truth = 0;
    std::map<int, std::pair<int64_t, size_t>> votes;  // label → (count, first point)
  };
  std::map<int, Tally> groups;
  for (size_t i = 0; i < predicted.size(); ++i) {
    auto [it, added] = groups.try_emplace(group[i]);
    Tally& t = it->second;
    if (added) t.truth = truth[i];
    if (t.truth != truth[i]) return Status::InvalidArgument("majority: a group with two labels");
    auto [v, first] = t.votes.try_emplace(predicted[i], 0, i);
    ++v->second.first;
  }
  GroupAccuracy out;
  for (const auto& [id, t] : groups) {
    int best = 0;
    std::pair<int64_t, size_t> best_rank{-1, 0};
    for (const auto& [label, count_first] : t.votes) {
      // More votes first, then the earlier first prediction.
      if (count_first.first > best_rank.first ||
          (count_first.first == best_rank.first && count_first.second < best_rank.second)) {
        best = label;
        best_rank = count_first;
      }
    }
    ++out.groups;
    out.correct += best == t.truth;
  }
  return out;
}

}  // namespace phri
