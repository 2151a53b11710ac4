#include "phri/batch.h"

#include <algorithm>

namespace phri {
namespace {

MatrixF zscore(const MatrixD& raw, const VectorD& mean, const VectorD& std) {
  MatrixF out(raw.rows(), raw.cols());
  for (Index t = 0; t < raw.rows(); ++t) {
    for (Index k = 0; k < raw.cols(); ++k) {
      out(t, k) = static_cast<float>((raw(t, k) - mean[k]) / std[k]);
    }
  }
  return out;
}

void gather_rows(const std::vector<MatrixF>& source, const std::vector<int>& rows, int t,
                 MatrixF& out) {
  for (size_t b = 0; b < rows.size(); ++b) {
    const MatrixF& m = source[rows[b]];
    if (t < m.rows()) {
      out.row(b) = m.row(t);
    } else {
      out.row(b).setZero();
    }
  }
}

}  // namespace

NormalizedData normalize(const Dataset& dataset) {
  const Normalization& n = dataset.normalization;
  NormalizedData out;
  out.obs_dim = dataset.obs_dim;
  out.act_dim = dataset.act_dim;
  out.obs.reserve(dataset.trajectories.size());
  out.act.reserve(dataset.trajectories.size());
  for (const Trajectory& traj : dataset.trajectories) {
    out.obs.push_back(zscore(traj.obs, n.obs_mean, n.obs_std));
    out.act.push_back(zscore(traj.act, n.act_mean, n.act_std));
  }
  return out;
}

void shuffle_indices(std::vector<int>& indices, Rng& rng) {
  for (size_t i = indices.size(); i > 1; --i) {
    const size_t j = static_cast<size_t>(rng.below(i));
    std::swap(indices[i - 1], indices[j]);
  }
}

std::vector<std::pair<int, int>> cut_batches(int count, int batch_size) {
  std::vector<std::pair<int, int>> out;
  for (int begin = 0; begin < count; begin += batch_size) {
    out.emplace_back(begin, std::min(count, begin + batch_size));
  }
  return out;
}

void Batch::assign(const NormalizedData& data, const int* indices, int count) {
  data_ = &data;
  rows_.assign(indices, indices + count);
  lengths_.resize(count);
  steps_ = 0;
  for (int b = 0; b < count; ++b) {
    lengths_[b] = static_cast<int>(data.obs[rows_[b]].rows());
    steps_ = std::max(steps_, lengths_[b] - 1);
  }
}

int Batch::active_count(int t) const {
  int n = 0;
  for (int length : lengths_) n += t + 1 < length;
  return n;
}

void Batch::observations(int t, MatrixF& out) const {
  gather_rows(data_->obs, rows_, t, out);
}

void Batch::actions(int t, MatrixF& out) const {
  gather_rows(data_->act, rows_, t, out);
}

void Batch::weights(int t, VectorF& w) const {
  const int n = active_count(t);
  const float share = n > 0 ? 1.0f / static_cast<float>(n) : 0.0f;
  for (int b = 0; b < size(); ++b) w[b] = active(b, t) ? share : 0.0f;
}

}  // namespace phri
