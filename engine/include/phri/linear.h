// Fully connected layer y = x·Wᵀ + b over batch-major rows (PyTorch nn.Linear: weight [out, in],
// bias [out]). forward and backward side by side; gradients accumulate (+=) until zero_grad().
// The float layer's three products run on oneDNN (phri/matmul.h), the double one's on Eigen.
// Not thread-safe: forward caches a view of its input for backward.
#pragma once

#include <string>
#include <vector>

#include "phri/matmul.h"
#include "phri/parameter.h"
#include "phri/rng.h"
#include "phri/tensor.h"

namespace phri {

template <typename T>
class Linear {
 public:
  Linear() = default;
  // A layer with PyTorch's default initialization: weight, then bias, each
  // U(−1/√in, 1/√in) drawn row-major from rng.
  Linear(Index in, Index out, Rng& rng);

  Index in_dim() const { return weight_.cols(); }
  Index out_dim() const { return weight_.rows(); }

  // Returns y = x·Wᵀ + b, [B, out], an internal buffer valid until the next forward.
  // x is [B, in]: a matrix or a column block of a wider row-major matrix (binds without a
  // copy). The layer keeps a view of x for backward: x must stay alive and unchanged until
  // then (pass storage, never an expression). Allocates only when B changes.
  const Matrix<T>& forward(const Eigen::Ref<const Matrix<T>>& x);
  // As forward(x) for x = xtᵀ, with the input given neuron-major: xt is [in, B] (such as the
  // first B columns of a reservoir plane), read in place without a transposed copy. The
  // same numbers as forward(xtᵀ) to the bit; the view of xt is kept in the same way.
  const Matrix<T>& forward_transposed(const Eigen::Ref<const Matrix<T>>& xt);

  // Given dy = ∂L/∂y [B, out] of the last forward: dW += dyᵀ·x, db += Σ_rows dy.
  void backward(const Eigen::Ref<const Matrix<T>>& dy);
  // As backward(dy), and writes dx = dy·W into dx, which must be [B, in] (may be a block).
  void backward(const Eigen::Ref<const Matrix<T>>& dy, Eigen::Ref<Matrix<T>> dx);
  // As backward(dy), and adds dy·W to dx ([B, in]), for inputs that feed several consumers.
  void backward_add(const Eigen::Ref<const Matrix<T>>& dy, Eigen::Ref<Matrix<T>> dx);

  void zero_grad();
  // Appends "<prefix>.weight" [out, in] and "<prefix>.bias" [out].
  void collect_parameters(const std::string& prefix, std::vector<ParameterRef<T>>& out);

  Matrix<T>& weight() { return weight_; }
  Vector<T>& bias() { return bias_; }
  const Matrix<T>& weight() const { return weight_; }
  const Vector<T>& bias() const { return bias_; }
  const Matrix<T>& weight_grad() const { return weight_grad_; }
  const Vector<T>& bias_grad() const { return bias_grad_; }

 private:
  using ConstView = Eigen::Map<const Matrix<T>, 0, Eigen::OuterStride<>>;
  // The last forward's input as given: x [B, in], or xt [in, B] when x_transposed_.
  ConstView input() const {
    return ConstView(x_data_, x_rows_, x_cols_, Eigen::OuterStride<>(x_stride_));
  }
  void keep_input(const Eigen::Ref<const Matrix<T>>& x, bool transposed);
  // y = x·Wᵀ + b into y_, for x [B, in] of any storage order.
  template <typename X>
  const Matrix<T>& affine(const X& x);
  Index batch_rows() const { return x_transposed_ ? x_cols_ : x_rows_; }
  // The last forward's input as the [B, in] operand of a product.
  MatrixView input_view() const;
  // dx = dy·W (add: dx += dy·W).
  void input_gradient(const Eigen::Ref<const Matrix<T>>& dy, Eigen::Ref<Matrix<T>> dx, bool add);

  Matrix<T> weight_, weight_grad_;  // [out, in]
  Vector<T> bias_, bias_grad_;      // [out]
  Matrix<T> y_;                     // [B, out]
  const T* x_data_ = nullptr;       // view of the last forward's input
  Index x_rows_ = 0, x_cols_ = 0, x_stride_ = 0;
  bool x_transposed_ = false;
  // The float layer's products (forward, weight gradient, input gradient), one plan cache each.
  Matmul forward_mm_, weight_grad_mm_, input_grad_mm_;
};

}  // namespace phri
