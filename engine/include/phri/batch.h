// Normalized float32 trajectories and the batches the trainer walks through time (SPEC §4, §7).
// Trajectories may differ in length: a batch runs for the longest one and marks, per step,
// which rows still have a target o_{t+1}. Not thread-safe; const methods are.
#pragma once

#include <vector>

#include "phri/dataset.h"
#include "phri/rng.h"
#include "phri/tensor.h"

namespace phri {

// The dataset's trajectories z-scored with its normalization, in float32 (dataset order).
struct NormalizedData {
  int obs_dim = 0;
  int act_dim = 0;
  std::vector<MatrixF> obs;  // [T_i, obs_dim]
  std::vector<MatrixF> act;  // [T_i, act_dim]
};

// (x − mean) / std per column for every trajectory; the normalization's sizes must match the
// dataset's dimensions (checked by the caller).
NormalizedData normalize(const Dataset& dataset);

// A seeded Fisher–Yates shuffle of indices: for i = n−1 … 1, swap i with rng.below(i + 1).
void shuffle_indices(std::vector<int>& indices, Rng& rng);

// Cuts order into consecutive batches of at most batch_size (the last may be smaller; a batch
// size above the count gives one batch). Returns [begin, end) pairs into order.
std::vector<std::pair<int, int>> cut_batches(int count, int batch_size);

// B trajectories of NormalizedData, read step by step. Steps t = 0 … steps()−1 are the loss
// steps: o_t, a_t → o_{t+1}. Rows whose trajectory has ended read zeros and get weight 0.
class Batch {
 public:
  // Selects data trajectories indices[0 … count). Allocates only when count grows.
  void assign(const NormalizedData& data, const int* indices, int count);

  int size() const { return static_cast<int>(rows_.size()); }
  // Loss steps of the longest trajectory (T_max − 1; 0 for trajectories of one step).
  int steps() const { return steps_; }
  // Dataset index of row b.
  int trajectory(int b) const { return rows_[b]; }
  // True when row b has a loss step t (t + 1 < T_b).
  bool active(int b, int t) const { return t + 1 < lengths_[b]; }
  // Rows active at step t.
  int active_count(int t) const;

  // Writes o_t into out [B, obs_dim] and a_t into act [B, act_dim] (zeros past a row's end).
  // out must already have the size; nothing is allocated.
  void observations(int t, MatrixF& out) const;
  void actions(int t, MatrixF& out) const;
  // Per-row loss weights at step t: 1/active_count(t) for active rows, 0 for the others (the
  // batch mean of SPEC §2 over the rows that have the step). w must have size B.
  void weights(int t, VectorF& w) const;

 private:
  const NormalizedData* data_ = nullptr;
  std::vector<int> rows_;
  std::vector<int> lengths_;
  int steps_ = 0;
};

}  // namespace phri
