// The batched reservoir update (Reservoir::step) and the state it runs on. The state is
// neuron-major (reservoir.h), so every operation runs over the batch's lanes of one neuron: the
// ≈2 sources of a neuron are whole rows of the old state, one multiply-add per lane each, and
// the activation and leak are elementwise over the lanes. Compiled with -ffp-contract=off: each
// product and sum rounds as written and std::fma is used where a fused multiply-add is meant,
// so the lanes of a vector and any scalar remainder compute the same bits, and a trajectory's
// numbers do not depend on the batch it is in or its row there.

#include <immintrin.h>

#include <algorithm>
#include <cassert>
#include <cmath>

#include "phri/reservoir.h"

namespace phri {
namespace {

constexpr Index kLanes = ReservoirState::kLanes;
// Neurons activated together: their moduli and activations (kChunk × stride floats) stay in L1.
constexpr Index kChunk = 32;

using AlignedArray = Eigen::Map<Eigen::ArrayXf, Eigen::AlignedMax>;
using ConstAlignedArray = Eigen::Map<const Eigen::ArrayXf, Eigen::AlignedMax>;

// x ← √x over n values, correctly rounded in every lane: the same value as std::sqrt, but
// vectorized (std::sqrt keeps its errno path scalar, and Eigen's packet square root under
// EIGEN_FAST_MATH is an approximation).
void sqrt_in_place(float* x, Index n) {
  Index i = 0;
#if defined(__AVX512F__)
  for (; i + 16 <= n; i += 16) _mm512_storeu_ps(x + i, _mm512_sqrt_ps(_mm512_loadu_ps(x + i)));
#elif defined(__AVX__)
  for (; i + 8 <= n; i += 8) _mm256_storeu_ps(x + i, _mm256_sqrt_ps(_mm256_loadu_ps(x + i)));
#endif
  for (; i < n; ++i) x[i] = std::sqrt(x[i]);
}

// Rows of `plane` as its row count and a stride of at least `batch`, a multiple of kLanes.
void shape_plane(MatrixF& plane, Index rows, Index batch) {
  const Index stride = (std::max<Index>(batch, 1) + kLanes - 1) / kLanes * kLanes;
  if (plane.rows() != rows || plane.cols() != stride) plane.setZero(rows, stride);
}

}  // namespace

void ReservoirState::reset(Index batch_size, Index n) {
  batch = batch_size;
  shape_plane(re, n, batch);
  shape_plane(im, n, batch);
  re.setZero();
  im.setZero();
}

Matrix<cfloat> ReservoirState::h() const {
  Matrix<cfloat> out(batch, size());
  for (Index b = 0; b < batch; ++b) {
    for (Index j = 0; j < size(); ++j) out(b, j) = at(b, j);
  }
  return out;
}

void Reservoir::step(const MatrixF& u, ReservoirState& state) const {
  assert(u.rows() == state.batch && u.cols() == n_in_ && state.size() == n_);
  shape_plane(state.input, n_in_, state.batch);
  shape_plane(state.pre_re, n_, state.batch);
  shape_plane(state.pre_im, n_, state.batch);
  shape_plane(state.modulus, kChunk, state.batch);
  shape_plane(state.activation, kChunk, state.batch);
  for (Index i = 0; i < n_in_; ++i) {
    for (Index b = 0; b < state.batch; ++b) state.input(i, b) = u(b, i);
  }
  if (complex_) {
    step_lanes<true>(state);
  } else {
    step_lanes<false>(state);
  }
}

// Pre-activations x_j = b_j + Σ w_in[i,j]·u_i + Σ w_rc[i,j]·h_i of every neuron first (the
// sources are read from the old state), each term one fused multiply-add per lane in the order
// of the entries, summed in registers one block of lanes at a time; then, chunk by chunk, the
// activation and h ← h + γ·(act − h), written over the pre-activations, whose planes are then
// swapped with the state's: the old state is only read, so a reader of it (the feature layers'
// backward) may run during the step.
template <bool kComplex>
void Reservoir::step_lanes(ReservoirState& state) const {
  const Index stride = state.stride();
  const float* __restrict in = state.input.data();
  const float* __restrict h_re = state.re.data();
  const float* __restrict h_im = state.im.data();
  for (Index j = 0; j < n_; ++j) {
    for (Index l0 = 0; l0 < stride; l0 += kLanes) {
      // One block of lanes summed in registers, stored once.
      float ar[kLanes], ai[kLanes];
      for (Index l = 0; l < kLanes; ++l) ar[l] = b_re_[j];
      if constexpr (kComplex) {
        for (Index l = 0; l < kLanes; ++l) ai[l] = b_im_[j];
      }
      for (int32_t k = in_start_[j]; k < in_start_[j + 1]; ++k) {
        const float wr = in_re_[k], wi = in_im_[k];
        const float* __restrict v = in + in_src_[k] * stride + l0;
        for (Index l = 0; l < kLanes; ++l) ar[l] = std::fma(wr, v[l], ar[l]);
        if constexpr (kComplex) {
          for (Index l = 0; l < kLanes; ++l) ai[l] = std::fma(wi, v[l], ai[l]);
        }
      }
      for (int32_t k = rc_start_[j]; k < rc_start_[j + 1]; ++k) {
        const float wr = rc_re_[k], wi = rc_im_[k];
        const float* __restrict vr = h_re + rc_src_[k] * stride + l0;
        const float* __restrict vi = h_im + rc_src_[k] * stride + l0;
        if constexpr (kComplex) {
          // x += w·v = (wr·vr − wi·vi) + i·(wr·vi + wi·vr)
          for (Index l = 0; l < kLanes; ++l) {
            ar[l] = std::fma(-wi, vi[l], std::fma(wr, vr[l], ar[l]));
            ai[l] = std::fma(wi, vr[l], std::fma(wr, vi[l], ai[l]));
          }
        } else {
          for (Index l = 0; l < kLanes; ++l) ar[l] = std::fma(wr, vr[l], ar[l]);
        }
      }
      float* __restrict xr = state.pre_re.data() + j * stride + l0;
      for (Index l = 0; l < kLanes; ++l) xr[l] = ar[l];
      if constexpr (kComplex) {
        float* __restrict xi = state.pre_im.data() + j * stride + l0;
        for (Index l = 0; l < kLanes; ++l) xi[l] = ai[l];
      }
    }
  }

  for (Index j0 = 0; j0 < n_; j0 += kChunk) {
    const Index rows = std::min<Index>(kChunk, n_ - j0), count = rows * stride;
    float* __restrict xr = state.pre_re.data() + j0 * stride;
    float* __restrict xi = state.pre_im.data() + j0 * stride;
    float* __restrict act = state.activation.data();
    if constexpr (kComplex) {
      // act = tanh(|x|)·e^{i arg x} = x·tanh(|x|)/|x|, and act(0) = 0.
      float* __restrict mag = state.modulus.data();
      for (Index i = 0; i < count; ++i) mag[i] = std::fma(xr[i], xr[i], xi[i] * xi[i]);
      sqrt_in_place(mag, count);
      AlignedArray(act, count) = ConstAlignedArray(mag, count).tanh();
      for (Index i = 0; i < count; ++i) act[i] = mag[i] > 0.0f ? act[i] / mag[i] : 0.0f;
      for (Index r = 0; r < rows; ++r) {
        const float gr = g_re_[j0 + r], gi = g_im_[j0 + r];
        const float* __restrict hr = h_re + (j0 + r) * stride;
        const float* __restrict hi = h_im + (j0 + r) * stride;
        const Index o = r * stride;
        for (Index l = 0; l < stride; ++l) {
          const float dr = xr[o + l] * act[o + l] - hr[l];
          const float di = xi[o + l] * act[o + l] - hi[l];
          xr[o + l] = std::fma(-gi, di, std::fma(gr, dr, hr[l]));
          xi[o + l] = std::fma(gi, dr, std::fma(gr, di, hi[l]));
        }
      }
    } else {
      AlignedArray(act, count) = ConstAlignedArray(xr, count).tanh();
      for (Index r = 0; r < rows; ++r) {
        const float g = g_re_[j0 + r];
        const float* __restrict hr = h_re + (j0 + r) * stride;
        const Index o = r * stride;
        for (Index l = 0; l < stride; ++l) xr[o + l] = std::fma(g, act[o + l] - hr[l], hr[l]);
      }
    }
  }
  // The new state was written over the pre-activations: their planes become the state's.
  state.re.swap(state.pre_re);
  if constexpr (kComplex) state.im.swap(state.pre_im);
}

void Reservoir::real_part(const ReservoirState& state, MatrixF& out) {
  const Index n = state.size(), batch = state.batch;
  out.resize(batch, n);
  // Blocks of kLanes neurons: their rows of the plane stay in L1 while the batch is written.
  for (Index j0 = 0; j0 < n; j0 += kLanes) {
    const Index j1 = std::min<Index>(j0 + kLanes, n);
    for (Index b = 0; b < batch; ++b) {
      for (Index j = j0; j < j1; ++j) out(b, j) = state.re(j, b);
    }
  }
}

}  // namespace phri
