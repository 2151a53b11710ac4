#include "phri/batch.h"

#include <algorithm>

namespace phri {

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

void Batch::assign(const JobData& data, const int* indices, int count) {
  data_ = &data;
  rows_.assign(indices, indices + count);
  lengths_.resize(count);
  steps_ = 0;
  for (int b = 0; b < count; ++b) {
    lengths_[b] = data.trajectories()[rows_[b]].steps;
    steps_ = std::max(steps_, lengths_[b] - 1);
  }
  window_.resize(static_cast<size_t>(count) * kWindow * data.step_width());
  window_valid_ = false;
}

int Batch::active_count(int t) const {
  int n = 0;
  for (int length : lengths_) n += t + 1 < length;
  return n;
}

Status Batch::fill(int first) {
  const size_t per_row = static_cast<size_t>(kWindow) * data_->step_width();
  for (int b = 0; b < size(); ++b) {
    const int count = std::min(kWindow, lengths_[b] - first);
    if (count <= 0) continue;
    Status s = data_->read(rows_[b], first, count, window_.data() + b * per_row);
    if (!s.ok()) return s;
  }
  window_first_ = first;
  window_valid_ = true;
  return Status::Ok();
}

const float* Batch::step_of(int b, int t) const {
  if (t >= lengths_[b]) return nullptr;
  const size_t step = static_cast<size_t>(b) * kWindow + static_cast<size_t>(t - window_first_);
  return window_.data() + step * data_->step_width();
}

Status Batch::read_step(int t, MatrixF& obs, MatrixF& obs_next, MatrixF& act) {
  if (!window_valid_ || t < window_first_ || t + 1 >= window_first_ + kWindow) {
    Status s = fill(t);
    if (!s.ok()) return s;
  }
  const int o = data_->obs_dim(), a = data_->act_dim();
  for (int b = 0; b < size(); ++b) {
    const float* now = step_of(b, t);
    const float* next = step_of(b, t + 1);
    for (int k = 0; k < o; ++k) {
      obs(b, k) = now != nullptr ? now[k] : 0.0f;
      obs_next(b, k) = next != nullptr ? next[k] : 0.0f;
    }
    for (int k = 0; k < a; ++k) act(b, k) = now != nullptr ? now[o + k] : 0.0f;
  }
  return Status::Ok();
}

void Batch::weights(int t, VectorF& w) const {
  const int n = active_count(t);
  const float share = n > 0 ? 1.0f / static_cast<float>(n) : 0.0f;
  for (int b = 0; b < size(); ++b) w[b] = active(b, t) ? share : 0.0f;
}

}  // namespace phri
