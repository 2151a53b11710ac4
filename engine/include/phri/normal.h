// Diagonal Normal distribution heads (docs/model.md#modules). A head output is a batch-major matrix
// [B, 2d] = [mean | raw scale] with scale σ = softplus(raw) + 1e-3. Each value comes with its
// gradient beside it; gradient functions ADD into matrices of the head's own layout, scaled by
// `weight` (e.g. the loss coefficient divided by B), so several terms can share one buffer.
// Stateless and thread-safe.
#pragma once

#include <cmath>

#include "phri/tensor.h"

namespace phri {

// The floor added to every softplus scale (docs/model.md#modules).
inline constexpr double kMinScale = 1e-3;

// log(1 + eˣ) without overflow or loss of precision for large |x|.
template <typename T>
inline T softplus(T x) {
  return x > T(0) ? x + std::log1p(std::exp(-x)) : std::log1p(std::exp(x));
}

// 1/(1 + e⁻ˣ), the derivative of softplus, stable for large |x|.
template <typename T>
inline T sigmoid(T x) {
  if (x >= T(0)) return T(1) / (T(1) + std::exp(-x));
  const T e = std::exp(x);
  return e / (T(1) + e);
}

// σ = softplus(raw) + 1e-3.
template <typename T>
inline T scale_from_raw(T raw) {
  return softplus(raw) + T(kMinScale);
}

// Writes σ [B, d] of a head [B, 2d] (the mean is head.leftCols(d)).
template <typename T>
void normal_scale(const Eigen::Ref<const Matrix<T>>& head, Eigen::Ref<Matrix<T>> scale);

// out[b] = Σ_j log N(x_bj; μ_bj, σ_bj). x is [B, d], out [B].
template <typename T>
void normal_log_prob(const Eigen::Ref<const Matrix<T>>& head, const Eigen::Ref<const Matrix<T>>& x,
                     Eigen::Ref<Vector<T>> out);
// dhead += weight·∂out_b/∂head for every row b: ∂/∂μ = z/σ, ∂/∂raw = (z² − 1)/σ·sigmoid(raw)
// with z = (x − μ)/σ.
template <typename T>
void normal_log_prob_backward(const Eigen::Ref<const Matrix<T>>& head,
                              const Eigen::Ref<const Matrix<T>>& x, T weight,
                              Eigen::Ref<Matrix<T>> dhead);
// As above, and also dx += weight·∂out_b/∂x = −weight·z/σ (dx is [B, d]).
template <typename T>
void normal_log_prob_backward(const Eigen::Ref<const Matrix<T>>& head,
                              const Eigen::Ref<const Matrix<T>>& x, T weight,
                              Eigen::Ref<Matrix<T>> dhead, Eigen::Ref<Matrix<T>> dx);

// Reparameterized sample x = μ + σ⊙ε with ε [B, d] given; writes x [B, d].
template <typename T>
void normal_sample(const Eigen::Ref<const Matrix<T>>& head, const Eigen::Ref<const Matrix<T>>& eps,
                   Eigen::Ref<Matrix<T>> x);
// Backward of normal_sample given dx = ∂L/∂x: dhead.mean += dx, dhead.raw += dx⊙ε⊙sigmoid(raw).
template <typename T>
void normal_sample_backward(const Eigen::Ref<const Matrix<T>>& head,
                            const Eigen::Ref<const Matrix<T>>& eps,
                            const Eigen::Ref<const Matrix<T>>& dx, Eigen::Ref<Matrix<T>> dhead);

// out[b] = Σ_j KL(N(μq, σq) ‖ N(μp, σp)) = Σ_j log(σp/σq) + (σq² + (μq − μp)²)/(2σp²) − ½.
// q and p are heads of the same shape [B, 2d]; out is [B].
template <typename T>
void normal_kl(const Eigen::Ref<const Matrix<T>>& q, const Eigen::Ref<const Matrix<T>>& p,
               Eigen::Ref<Vector<T>> out);
// dq += weight·∂out_b/∂q and dp += weight·∂out_b/∂p (all four: μq, raw q, μp, raw p).
template <typename T>
void normal_kl_backward(const Eigen::Ref<const Matrix<T>>& q, const Eigen::Ref<const Matrix<T>>& p,
                        T weight, Eigen::Ref<Matrix<T>> dq, Eigen::Ref<Matrix<T>> dp);

}  // namespace phri
