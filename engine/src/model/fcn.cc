#include "phri/fcn.h"

namespace phri {

template <typename T>
Fcn<T>::Fcn(Index in, Index hidden, Index out, Rng& rng)
    : l0_(in, hidden, rng),
      l3_(hidden, hidden, rng),
      l6_(hidden, out, rng),
      n1_(LayerNorm<T>::with_relu(hidden)),
      n4_(LayerNorm<T>::with_relu(hidden)) {}

template <typename T>
const Matrix<T>& Fcn<T>::forward(const Eigen::Ref<const Matrix<T>>& x) {
  return forward_from_first(l0_.forward(x));
}

template <typename T>
const Matrix<T>& Fcn<T>::forward_transposed(const Eigen::Ref<const Matrix<T>>& xt) {
  return forward_from_first(l0_.forward_transposed(xt));
}

template <typename T>
const Matrix<T>& Fcn<T>::forward_from_first(const Matrix<T>& y0) {
  const Matrix<T>& h2 = n1_.forward(y0);
  const Matrix<T>& h5 = n4_.forward(l3_.forward(h2));
  return l6_.forward(h5);
}

template <typename T>
void Fcn<T>::backward_to_first(const Eigen::Ref<const Matrix<T>>& dy) {
  g_a_.resize(dy.rows(), hidden_dim());
  g_b_.resize(dy.rows(), hidden_dim());
  l6_.backward(dy, g_a_);
  n4_.backward(g_a_, g_a_);
  l3_.backward(g_a_, g_b_);  // a GEMM: its output must not alias its input
  n1_.backward(g_b_, g_b_);
}

template <typename T>
void Fcn<T>::backward(const Eigen::Ref<const Matrix<T>>& dy) {
  backward_to_first(dy);
  l0_.backward(g_b_);
}

template <typename T>
void Fcn<T>::backward(const Eigen::Ref<const Matrix<T>>& dy, Eigen::Ref<Matrix<T>> dx) {
  backward_to_first(dy);
  l0_.backward(g_b_, dx);
}

template <typename T>
void Fcn<T>::backward_add(const Eigen::Ref<const Matrix<T>>& dy, Eigen::Ref<Matrix<T>> dx) {
  backward_to_first(dy);
  l0_.backward_add(g_b_, dx);
}

template <typename T>
void Fcn<T>::zero_grad() {
  l0_.zero_grad();
  n1_.zero_grad();
  l3_.zero_grad();
  n4_.zero_grad();
  l6_.zero_grad();
}

template <typename T>
void Fcn<T>::collect_parameters(const std::string& prefix, std::vector<ParameterRef<T>>& out) {
  l0_.collect_parameters(prefix + ".0", out);
  n1_.collect_parameters(prefix + ".1", out);
  l3_.collect_parameters(prefix + ".3", out);
  n4_.collect_parameters(prefix + ".4", out);
  l6_.collect_parameters(prefix + ".6", out);
}

template class Fcn<float>;
template class Fcn<double>;

}  // namespace phri
