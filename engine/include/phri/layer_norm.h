// Layer normalization over the columns of each row (PyTorch nn.LayerNorm(dim): biased variance,
// eps 1e-5, weight starts at 1, bias at 0). Statistics and the backward row sums are fused
// single passes. Gradients accumulate (+=) until zero_grad(). Not thread-safe (caches).
#pragma once

#include <string>
#include <vector>

#include "phri/parameter.h"
#include "phri/tensor.h"

namespace phri {

template <typename T>
class LayerNorm {
 public:
  LayerNorm() = default;
  explicit LayerNorm(Index dim, double eps = 1e-5);
  // LayerNorm followed by ReLU (the FCN's pairs), in the same passes: forward returns
  // max(0, y), backward takes the gradient at that output (0 where y ≤ 0, as PyTorch's ReLU).
  // The numbers are those of the two layers applied one after the other.
  static LayerNorm with_relu(Index dim);

  Index dim() const { return weight_.size(); }

  // Returns y = (x − mean)/√(var + eps)·weight + bias per row, [B, dim], an internal buffer
  // valid until the next forward. Caches the normalized input and 1/σ per row (not x itself).
  const Matrix<T>& forward(const Eigen::Ref<const Matrix<T>>& x);

  // Given dy [B, dim] of the last forward: dweight += Σ dy⊙x̂, dbias += Σ dy, and writes
  // dx = (dx̂ − mean(dx̂) − x̂·mean(dx̂⊙x̂))/σ with dx̂ = dy⊙weight into dx ([B, dim]; may
  // alias dy).
  void backward(const Eigen::Ref<const Matrix<T>>& dy, Eigen::Ref<Matrix<T>> dx);

  void zero_grad();
  // Appends "<prefix>.weight" [dim] and "<prefix>.bias" [dim].
  void collect_parameters(const std::string& prefix, std::vector<ParameterRef<T>>& out);

  Vector<T>& weight() { return weight_; }
  Vector<T>& bias() { return bias_; }
  const Vector<T>& weight() const { return weight_; }
  const Vector<T>& bias() const { return bias_; }
  const Vector<T>& weight_grad() const { return weight_grad_; }
  const Vector<T>& bias_grad() const { return bias_grad_; }

 private:
  T eps_ = T(1e-5);
  bool relu_ = false;
  Vector<T> weight_, bias_, weight_grad_, bias_grad_;
  Matrix<T> y_;        // [B, dim]
  Matrix<T> xhat_;     // [B, dim] normalized input
  Vector<T> inv_std_;  // [B]
  RowVector<T> g_;     // [dim] one row's gradient at y, after the ReLU's mask
};

}  // namespace phri
