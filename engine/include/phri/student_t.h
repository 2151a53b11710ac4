// Diagonal Student-t distribution head of the decoder (docs/model.md#modules). A head output is a
// batch-major matrix [B, 3d] = [loc | raw scale | raw dof] with scale σ = softplus(raw) + 1e-3 and
// degrees of freedom ν = softplus(raw dof) + 1. Gradient functions ADD into a matrix of the head's
// layout, scaled by `weight`. All arithmetic runs in double whatever T is.
// Stateless and thread-safe.
#pragma once

#include "phri/tensor.h"

namespace phri {

// ν = softplus(raw) + 1.
double dof_from_raw(double raw);

// ln Γ(x) for x > 0, error below 1e-14 (relative; absolute near the roots 1 and 2); thread-safe,
// unlike std::lgamma, which writes the global signgam.
double log_gamma(double x);
// ψ(x) = d/dx ln Γ(x) for x > 0, error below 1e-14 (relative; absolute near its root 1.46).
double digamma(double x);

// out[b] = Σ_j ln StudentT(x_bj; loc_bj, σ_bj, ν_bj) with
// ln p = lnΓ((ν+1)/2) − lnΓ(ν/2) − ½ ln(νπ) − ln σ − (ν+1)/2 · ln(1 + z²/ν), z = (x − loc)/σ.
// x is [B, d], out [B].
template <typename T>
void student_t_log_prob(const Eigen::Ref<const Matrix<T>>& head,
                        const Eigen::Ref<const Matrix<T>>& x, Eigen::Ref<Vector<T>> out);
// student_t_log_prob and student_t_log_prob_backward (without dx) in one pass over the head,
// with the same numbers as the two calls: the terms both need are computed once.
template <typename T>
void student_t_log_prob_and_backward(const Eigen::Ref<const Matrix<T>>& head,
                                     const Eigen::Ref<const Matrix<T>>& x,
                                     Eigen::Ref<Vector<T>> out, T weight,
                                     Eigen::Ref<Matrix<T>> dhead);
// dhead += weight·∂out_b/∂head for every row (loc, raw scale and raw dof blocks).
template <typename T>
void student_t_log_prob_backward(const Eigen::Ref<const Matrix<T>>& head,
                                 const Eigen::Ref<const Matrix<T>>& x, T weight,
                                 Eigen::Ref<Matrix<T>> dhead);
// As above, and also dx += weight·∂out_b/∂x ([B, d]).
template <typename T>
void student_t_log_prob_backward(const Eigen::Ref<const Matrix<T>>& head,
                                 const Eigen::Ref<const Matrix<T>>& x, T weight,
                                 Eigen::Ref<Matrix<T>> dhead, Eigen::Ref<Matrix<T>> dx);

}  // namespace phri
