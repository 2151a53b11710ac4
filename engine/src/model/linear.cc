#include "phri/linear.h"

#include <cmath>
#include <type_traits>

namespace phri {

template <typename T>
Linear<T>::Linear(Index in, Index out, Rng& rng)
    : weight_(out, in),
      weight_grad_(Matrix<T>::Zero(out, in)),
      bias_(out),
      bias_grad_(Vector<T>::Zero(out)) {
  // PyTorch nn.Linear.reset_parameters: kaiming_uniform(a=√5) gives bound 1/√fan_in.
  const double bound = 1.0 / std::sqrt(static_cast<double>(in));
  for (Index i = 0; i < weight_.size(); ++i) weight_.data()[i] = T(rng.uniform(-bound, bound));
  for (Index i = 0; i < bias_.size(); ++i) bias_[i] = T(rng.uniform(-bound, bound));
}

template <typename T>
void Linear<T>::keep_input(const Eigen::Ref<const Matrix<T>>& x, bool transposed) {
  x_data_ = x.data();
  x_rows_ = x.rows();
  x_cols_ = x.cols();
  x_stride_ = x.outerStride();
  x_transposed_ = transposed;
}

template <typename T>
MatrixView Linear<T>::input_view() const {
  if constexpr (std::is_same_v<T, float>) {
    const MatrixView stored{x_data_, x_rows_, x_cols_, x_stride_, 1};
    return x_transposed_ ? stored.transposed() : stored;
  } else {
    return {};
  }
}

template <typename T>
template <typename X>
const Matrix<T>& Linear<T>::affine(const X& x) {
  eigen_assert(x.cols() == in_dim());
  y_.resize(x.rows(), out_dim());
  if constexpr (std::is_same_v<T, float>) {
    forward_mm_.compute(input_view(), view_of(weight_).transposed(), y_.data(), y_.cols(), false,
                        bias_.data());
  } else {
    y_.rowwise() = bias_.transpose();
    y_.noalias() += x * weight_.transpose();
  }
  return y_;
}

template <typename T>
const Matrix<T>& Linear<T>::forward(const Eigen::Ref<const Matrix<T>>& x) {
  keep_input(x, false);
  return affine(x);
}

template <typename T>
const Matrix<T>& Linear<T>::forward_transposed(const Eigen::Ref<const Matrix<T>>& xt) {
  keep_input(xt, true);
  return affine(xt.transpose());
}

template <typename T>
void Linear<T>::backward(const Eigen::Ref<const Matrix<T>>& dy) {
  eigen_assert(dy.rows() == batch_rows() && dy.cols() == out_dim());
  if constexpr (std::is_same_v<T, float>) {
    weight_grad_mm_.compute(view_of(dy).transposed(), input_view(), weight_grad_.data(),
                            weight_grad_.cols(), true);
  } else if (x_transposed_) {
    weight_grad_.noalias() += dy.transpose() * input().transpose();
  } else {
    weight_grad_.noalias() += dy.transpose() * input();
  }
  bias_grad_.noalias() += dy.colwise().sum().transpose();
}

template <typename T>
void Linear<T>::input_gradient(const Eigen::Ref<const Matrix<T>>& dy, Eigen::Ref<Matrix<T>> dx,
                               bool add) {
  eigen_assert(dx.rows() == dy.rows() && dx.cols() == in_dim());
  if constexpr (std::is_same_v<T, float>) {
    input_grad_mm_.compute(view_of(dy), view_of(weight_), dx.data(), dx.outerStride(), add);
  } else if (add) {
    dx.noalias() += dy * weight_;
  } else {
    dx.noalias() = dy * weight_;
  }
}

template <typename T>
void Linear<T>::backward(const Eigen::Ref<const Matrix<T>>& dy, Eigen::Ref<Matrix<T>> dx) {
  backward(dy);
  input_gradient(dy, dx, false);
}

template <typename T>
void Linear<T>::backward_add(const Eigen::Ref<const Matrix<T>>& dy, Eigen::Ref<Matrix<T>> dx) {
  backward(dy);
  input_gradient(dy, dx, true);
}

template <typename T>
void Linear<T>::zero_grad() {
  weight_grad_.setZero();
  bias_grad_.setZero();
}

template <typename T>
void Linear<T>::collect_parameters(const std::string& prefix, std::vector<ParameterRef<T>>& out) {
  out.push_back({prefix + ".weight",
                 weight_.data(),
                 weight_grad_.data(),
                 weight_.size(),
                 {static_cast<int64_t>(out_dim()), static_cast<int64_t>(in_dim())}});
  out.push_back({prefix + ".bias",
                 bias_.data(),
                 bias_grad_.data(),
                 bias_.size(),
                 {static_cast<int64_t>(out_dim())}});
}

template class Linear<float>;
template class Linear<double>;

}  // namespace phri
