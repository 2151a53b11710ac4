#include "phri/layer_norm.h"

#include <cmath>

namespace phri {

template <typename T>
LayerNorm<T>::LayerNorm(Index dim, double eps)
    : eps_(T(eps)),
      weight_(Vector<T>::Ones(dim)),
      bias_(Vector<T>::Zero(dim)),
      weight_grad_(Vector<T>::Zero(dim)),
      bias_grad_(Vector<T>::Zero(dim)) {}

template <typename T>
LayerNorm<T> LayerNorm<T>::with_relu(Index dim) {
  LayerNorm<T> norm(dim);
  norm.relu_ = true;
  return norm;
}

template <typename T>
const Matrix<T>& LayerNorm<T>::forward(const Eigen::Ref<const Matrix<T>>& x) {
  eigen_assert(x.cols() == dim());
  const Index rows = x.rows(), n = dim();
  y_.resize(rows, n);
  xhat_.resize(rows, n);
  inv_std_.resize(rows);
  const T inv_n = T(1) / T(n);
  for (Index b = 0; b < rows; ++b) {
    auto xhat = xhat_.row(b);
    xhat = x.row(b).array() - x.row(b).sum() * inv_n;
    // Biased variance, as PyTorch.
    const T inv_std = T(1) / std::sqrt(xhat.squaredNorm() * inv_n + eps_);
    inv_std_[b] = inv_std;
    xhat *= inv_std;
    if (relu_) {
      y_.row(b).array() =
          (xhat.array() * weight_.transpose().array() + bias_.transpose().array()).max(T(0));
    } else {
      y_.row(b).array() = xhat.array() * weight_.transpose().array() + bias_.transpose().array();
    }
  }
  return y_;
}

template <typename T>
void LayerNorm<T>::backward(const Eigen::Ref<const Matrix<T>>& dy, Eigen::Ref<Matrix<T>> dx) {
  eigen_assert(dy.rows() == xhat_.rows() && dy.cols() == dim());
  const Index rows = dy.rows(), n = dim();
  const T inv_n = T(1) / T(n);
  const auto w = weight_.transpose().array();
  g_.resize(n);
  for (Index b = 0; b < rows; ++b) {
    if (relu_) {
      g_.array() = (y_.row(b).array() > T(0)).select(dy.row(b).array(), T(0));
    } else {
      g_ = dy.row(b);
    }
    const auto g = g_.array();
    const auto xhat = xhat_.row(b).array();
    // Parameter gradients and both row means from dy before dx (which may alias dy) is written.
    weight_grad_.transpose().array() += g * xhat;
    bias_grad_.transpose().array() += g;
    const T mean_g = (g * w).sum() * inv_n;
    const T mean_gx = (g * w * xhat).sum() * inv_n;
    dx.row(b).array() = inv_std_[b] * (g * w - mean_g - xhat * mean_gx);
  }
}

template <typename T>
void LayerNorm<T>::zero_grad() {
  weight_grad_.setZero();
  bias_grad_.setZero();
}

template <typename T>
void LayerNorm<T>::collect_parameters(const std::string& prefix,
                                      std::vector<ParameterRef<T>>& out) {
  const std::vector<int64_t> shape = {static_cast<int64_t>(dim())};
  out.push_back({prefix + ".weight", weight_.data(), weight_grad_.data(), dim(), shape});
  out.push_back({prefix + ".bias", bias_.data(), bias_grad_.data(), dim(), shape});
}

template class LayerNorm<float>;
template class LayerNorm<double>;

}  // namespace phri
