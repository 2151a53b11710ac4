// Reservoir computing modules (SPEC §1): real RC and complex CRC with fixed random sparse
// weights, updated in batches of B trajectories. Only Re(h) leaves a reservoir; its parameters
// are never trained and gradients never flow through its state.
// A Reservoir is immutable after creation; const methods are safe from several threads.
#pragma once

#include <complex>
#include <cstdint>
#include <vector>

#include "phri/rng.h"
#include "phri/tensor.h"

namespace phri {

using cfloat = std::complex<float>;

// One non-zero of a sparse matrix W (rows = source, cols = target: x_j = Σ_i W[i,j]·v_i).
struct SparseEntry {
  int32_t row;
  int32_t col;
  cfloat value;  // imag is 0 for real RC
};

// State of B trajectories: h [B, N], complex (imag stays 0 for real RC).
struct ReservoirState {
  Matrix<cfloat> h;
  // Zeros for `batch` trajectories of a reservoir of n neurons (h_{-1} = 0).
  void reset(Index batch, Index n);
};

class Reservoir {
 public:
  Reservoir() = default;
  // Draws a reservoir by every rule of SPEC §1 (sparsity N^-0.9, dead-input guard, spectral
  // radius 0.9, w_in and b divided by 1+n_in, leak γ with its phase bound).
  // zero_bias sets b = 0 (the free-response protocol).
  static Reservoir create(int n, int n_in, bool complex, Rng& rng, bool zero_bias = false);

  int size() const { return n_; }
  int input_dim() const { return n_in_; }
  bool is_complex() const { return complex_; }

  // h ← (1-γ)⊙h + γ⊙act(w_inᵀu + w_rcᵀh + b) for every row; u is [B, n_in], state [B, N].
  // Allocates nothing once state and scratch have their size.
  void step(const MatrixF& u, ReservoirState& state) const;
  // Writes Re(h) [B, N] into out.
  static void real_part(const ReservoirState& state, MatrixF& out);

  // Parameters, for checkpoints and tests. Entries are sorted row-major by (row, col).
  const std::vector<SparseEntry>& w_in() const { return w_in_; }
  const std::vector<SparseEntry>& w_rc() const { return w_rc_; }
  const std::vector<cfloat>& bias() const { return b_; }
  const std::vector<cfloat>& gamma() const { return gamma_; }

 private:
  int n_ = 0;
  int n_in_ = 0;
  bool complex_ = false;
  std::vector<SparseEntry> w_in_, w_rc_;
  std::vector<cfloat> b_, gamma_;
  // Column-compressed copies for the update (per target neuron j, its sources).
  std::vector<int32_t> rc_start_, rc_src_, in_start_, in_src_;
  std::vector<cfloat> rc_val_, in_val_;
};

}  // namespace phri
