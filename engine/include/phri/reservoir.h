// Reservoir computing modules (docs/model.md#reservoirs): real RC and complex CRC with fixed random
// sparse weights, updated in batches of B trajectories. Only Re(h) leaves a reservoir; its
// parameters are never trained and gradients never flow through its state. A Reservoir is immutable
// after creation; const methods are safe from several threads (each thread with its own
// ReservoirState).
#pragma once

#include <complex>
#include <cstdint>
#include <vector>

#include "phri/rng.h"
#include "phri/status.h"
#include "phri/tensor.h"

namespace phri {

using cfloat = std::complex<float>;

// One non-zero of a sparse matrix W (rows = source, cols = target: x_j = Σ_i W[i,j]·v_i).
struct SparseEntry {
  int32_t row;
  int32_t col;
  cfloat value;  // imag is 0 for real RC
};

// State of B trajectories, neuron-major: neuron j's values for the whole batch are row j of an
// [N, stride] plane (stride = B rounded up to kLanes), real and imaginary parts in separate
// planes, so that an update runs over the batch in whole vectors. Lanes past B are padding:
// updated like the others (lanes never mix) and never read out.
struct ReservoirState {
  static constexpr Index kLanes = 16;

  Index batch = 0;
  MatrixF re, im;  // [N, stride]; im stays 0 for real RC

  // Zeros for `batch` trajectories of a reservoir of n neurons (h_{-1} = 0).
  void reset(Index batch, Index n);
  Index size() const { return re.rows(); }
  Index stride() const { return re.cols(); }
  // h of trajectory b at neuron j.
  cfloat at(Index b, Index j) const { return {re(j, b), im(j, b)}; }
  // h as [B, N] (a copy, for tests and inspection).
  Matrix<cfloat> h() const;

  // Work space of Reservoir::step (the input transposed, the pre-activations, which become
  // the new state's planes, and one chunk of moduli and activations); sized on the first step
  // and reused, never part of the state proper.
  MatrixF input, pre_re, pre_im, modulus, activation;
};

// What Reservoir::create may vary (docs/model.md#reservoirs); the defaults are the paper's.
struct ReservoirKnobs {
  double radius = 0.9;  // spectral radius w_rc is scaled to, 0 < radius < 2
  double leak = 1.0;    // |γ| ~ U(0, leak], 0 < leak ≤ 1
  double phase = 1.0;   // CRC: φ ~ U[0, phase·arccos(|γ|/2)), 0 ≤ phase ≤ 1 (0: a real leak)
};

class Reservoir {
 public:
  Reservoir() = default;
  // Draws a reservoir by every rule of docs/model.md#reservoirs (sparsity N^-0.9, dead-input guard,
  // spectral radius 0.9, w_in and b divided by 1+n_in, leak γ with its phase bound). zero_bias sets
  // b = 0 (the free-response protocol); b is still drawn, so every other parameter is the same as
  // without zero_bias. Requires n >= 1 and n_in >= 0.
  //
  // Draw order from rng (fixed, so a seed always gives the same weights):
  //   1. w_in row-major over (i < n_in, j < N): uniform() < p decides a non-zero, whose value is
  //      uniform(-1,1) (CRC: real part, then imaginary part);
  //   2. dead-input guard, for each input row i without a non-zero in order: column below(N),
  //      then the value as in 1;
  //   3. w_rc row-major over (i, j), as in 1;
  //   4. b over j, as in 1;
  //   5. γ over j: |γ| = leak·(1 − uniform()) ∈ (0, leak]; CRC then
  //      φ = uniform()·(phase·arccos(|γ|/2)).
  // The spectral radius is computed in double on the drawn values before rounding to float,
  // and w_rc is scaled to knobs.radius. The same draws whatever the knobs, so the default knobs
  // give the paper's reservoir bit for bit.
  static Reservoir create(int n, int n_in, bool complex, Rng& rng, bool zero_bias = false,
                          const ReservoirKnobs& knobs = {});

  // A reservoir from stored parameters (a checkpoint, docs/formats.md#model-checkpoint): entries in
  // any order, each (row, col) at most once; b and gamma of size n. No rescaling is applied.
  // InvalidArgument when an index is out of range, repeated, or a size does not match.
  static Result<Reservoir> from_parameters(int n, int n_in, bool complex,
                                           std::vector<SparseEntry> w_in,
                                           std::vector<SparseEntry> w_rc, std::vector<cfloat> b,
                                           std::vector<cfloat> gamma);

  int size() const { return n_; }
  int input_dim() const { return n_in_; }
  bool is_complex() const { return complex_; }

  // h ← (1-γ)⊙h + γ⊙act(w_inᵀu + w_rcᵀh + b) for every trajectory; u is [B, n_in]. Every
  // trajectory's numbers are the same whatever the batch and its row in it. Allocates nothing
  // once the state's work space has its size. The old state's planes are only read: the new
  // state lands in the work space's planes, which are then swapped with them, so a view of
  // the old state.re taken before the step stays unchanged until the next step begins.
  void step(const MatrixF& u, ReservoirState& state) const;
  // Writes Re(h) [B, N] into out.
  static void real_part(const ReservoirState& state, MatrixF& out);

  // Parameters, for checkpoints and tests. Entries are sorted row-major by (row, col).
  const std::vector<SparseEntry>& w_in() const { return w_in_; }
  const std::vector<SparseEntry>& w_rc() const { return w_rc_; }
  const std::vector<cfloat>& bias() const { return b_; }
  const std::vector<cfloat>& gamma() const { return gamma_; }

 private:
  void build_columns();
  template <bool kComplex>
  void step_lanes(ReservoirState& state) const;

  int n_ = 0;
  int n_in_ = 0;
  bool complex_ = false;
  std::vector<SparseEntry> w_in_, w_rc_;
  std::vector<cfloat> b_, gamma_;
  // Column-compressed copies for the update (per target neuron j, its sources), with real and
  // imaginary parts in separate arrays so that the loops stay in plain float registers.
  std::vector<int32_t> rc_start_, rc_src_, in_start_, in_src_;
  std::vector<float> rc_re_, rc_im_, in_re_, in_im_;
  std::vector<float> b_re_, b_im_, g_re_, g_im_;
};

// The phase-amplitude activation of CRC, tanh(|x|)·e^{i·arg x}, with act(0) = 0.
cfloat phase_amplitude_tanh(cfloat x);

// Largest |eigenvalue| of the n×n sparse matrix given by its entries (complex spectrum), in
// double. Computed per strongly connected component of the sparsity graph: the spectrum is the
// union of the spectra of the SCCs' diagonal blocks, and an SCC of one node without a self loop
// contributes 0. Entries must have distinct (row, col) within [0, n).
double spectral_radius(int n, const std::vector<SparseEntry>& entries);

}  // namespace phri
