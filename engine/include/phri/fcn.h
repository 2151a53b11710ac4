// The model's fully connected network (docs/model.md#modules): Linear(in,H) → LayerNorm(H) → ReLU →
// Linear(H,H) → LayerNorm(H) → ReLU → Linear(H,out), with PyTorch nn.Sequential indices
// 0, 1, 3, 4, 6 for its parameters. Use: forward(x), later backward(dy); gradients accumulate
// (+=) until zero_grad(). Allocates only when the batch size changes. Not thread-safe.
#pragma once

#include <string>
#include <vector>

#include "phri/layer_norm.h"
#include "phri/linear.h"
#include "phri/parameter.h"
#include "phri/rng.h"
#include "phri/tensor.h"

namespace phri {

template <typename T>
class Fcn {
 public:
  Fcn() = default;
  // PyTorch default initialization, drawn in module order: layer 0 weight, bias, layer 3
  // weight, bias, layer 6 weight, bias (LayerNorms start at weight 1, bias 0).
  Fcn(Index in, Index hidden, Index out, Rng& rng);

  Index in_dim() const { return l0_.in_dim(); }
  Index hidden_dim() const { return l0_.out_dim(); }
  Index out_dim() const { return l6_.out_dim(); }

  // Returns the output [B, out], an internal buffer valid until the next forward.
  // x is [B, in]: a matrix or a column block of a wider row-major matrix (a concatenated input
  // is passed as a block of the buffer holding it, without a copy). The network keeps a view
  // of x: it must stay alive and unchanged until backward (pass storage, never an expression).
  const Matrix<T>& forward(const Eigen::Ref<const Matrix<T>>& x);
  // As forward(x) for x = xtᵀ, the input given neuron-major as xt [in, B] (Linear's
  // forward_transposed): the same numbers, without a transposed copy.
  const Matrix<T>& forward_transposed(const Eigen::Ref<const Matrix<T>>& xt);

  // Given dy = ∂L/∂output [B, out] of the last forward, accumulates parameter gradients.
  // Skips the input gradient (the cheapest call for inputs that are constants).
  void backward(const Eigen::Ref<const Matrix<T>>& dy);
  // As backward(dy), and writes ∂L/∂x into dx, which must be [B, in] (may be a block).
  void backward(const Eigen::Ref<const Matrix<T>>& dy, Eigen::Ref<Matrix<T>> dx);
  // As backward(dy), and adds ∂L/∂x to dx ([B, in]), for inputs with several consumers.
  void backward_add(const Eigen::Ref<const Matrix<T>>& dy, Eigen::Ref<Matrix<T>> dx);

  void zero_grad();
  // Appends "<prefix>.0.weight", ".0.bias", ".1.weight", ".1.bias", ".3.*", ".4.*", ".6.*"
  // in that order (docs/formats.md#model-checkpoint).
  void collect_parameters(const std::string& prefix, std::vector<ParameterRef<T>>& out);

  Linear<T>& linear0() { return l0_; }
  LayerNorm<T>& norm1() { return n1_; }
  Linear<T>& linear3() { return l3_; }
  LayerNorm<T>& norm4() { return n4_; }
  Linear<T>& linear6() { return l6_; }

 private:
  // Layers 1 … 6 on the output of layer 0.
  const Matrix<T>& forward_from_first(const Matrix<T>& y0);
  // Backward through layers 6 … 1; leaves ∂L/∂(output of layer 0) in g_b_.
  void backward_to_first(const Eigen::Ref<const Matrix<T>>& dy);

  Linear<T> l0_, l3_, l6_;
  LayerNorm<T> n1_, n4_;  // each with the ReLU after it (layers 2 and 5)
  Matrix<T> g_a_, g_b_;   // [B, H] gradient scratch, reused layer by layer
};

}  // namespace phri
