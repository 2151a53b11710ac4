// The batches the trainer walks through time (docs/model.md#epochs-and-batches), read from the
// job's staged data a window of steps at a time. Trajectories may differ in length: a batch runs
// for the longest one and marks, per step, which rows still have a target o_{t+1}. Not thread-safe;
// const methods are.
#pragma once

#include <vector>

#include "phri/job_data.h"
#include "phri/rng.h"
#include "phri/tensor.h"

namespace phri {

// A seeded Fisher–Yates shuffle of indices: for i = n−1 … 1, swap i with rng.below(i + 1).
void shuffle_indices(std::vector<int>& indices, Rng& rng);

// Cuts order into consecutive batches of at most batch_size (the last may be smaller; a batch
// size above the count gives one batch). Returns [begin, end) pairs into order.
std::vector<std::pair<int, int>> cut_batches(int count, int batch_size);

// B trajectories of a JobData, read step by step. Steps t = 0 … steps()−1 are the loss steps:
// o_t, a_t → o_{t+1}. Rows whose trajectory has ended read zeros and get weight 0.
class Batch {
 public:
  // Steps read from the file at once, per row.
  static constexpr int kWindow = 64;

  // Selects data trajectories indices[0 … count). Allocates only when count grows.
  void assign(const JobData& data, const int* indices, int count);

  int size() const { return static_cast<int>(rows_.size()); }
  // Loss steps of the longest trajectory (T_max − 1; 0 for trajectories of one step).
  int steps() const { return steps_; }
  // Dataset index of row b.
  int trajectory(int b) const { return rows_[b]; }
  // True when row b has a loss step t (t + 1 < T_b).
  bool active(int b, int t) const { return t + 1 < lengths_[b]; }
  // Rows active at step t.
  int active_count(int t) const;

  // Writes o_t into obs and o_{t+1} into obs_next [B, obs_dim], a_t into act [B, act_dim]
  // (zeros past a row's end), reading the next window from the file when step t + 1 is not in
  // the current one. The matrices must already have their sizes; nothing is allocated once
  // the batch size has been seen. IoError when the file cannot be read.
  Status read_step(int t, MatrixF& obs, MatrixF& obs_next, MatrixF& act);
  // Per-row loss weights at step t: 1/active_count(t) for active rows, 0 for the others (the
  // batch mean of docs/model.md#modules over the rows that have the step). w must have size B.
  void weights(int t, VectorF& w) const;

 private:
  Status fill(int first);
  // Row b's step t (inside the window), or nullptr past the row's end.
  const float* step_of(int b, int t) const;

  const JobData* data_ = nullptr;
  std::vector<int> rows_;
  std::vector<int> lengths_;
  int steps_ = 0;
  std::vector<float> window_;  // [B, kWindow, step width]
  int window_first_ = 0;       // steps [window_first_, window_first_ + kWindow) are held
  bool window_valid_ = false;
};

}  // namespace phri
