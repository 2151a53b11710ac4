// GCC 12 reports false -W(maybe-)uninitialized inside its AVX-512 intrinsics when Eigen's
// kernels are inlined here; the pragmas must precede every include to reach them.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"

#include "phri/relu.h"

namespace phri {

template <typename T>
const Matrix<T>& Relu<T>::forward(const Eigen::Ref<const Matrix<T>>& x) {
  y_.resize(x.rows(), x.cols());
  y_ = x.cwiseMax(T(0));
  return y_;
}

template <typename T>
void Relu<T>::backward(const Eigen::Ref<const Matrix<T>>& dy, Eigen::Ref<Matrix<T>> dx) const {
  eigen_assert(dy.rows() == y_.rows() && dy.cols() == y_.cols());
  dx.array() = (y_.array() > T(0)).select(dy.array(), T(0));
}

template class Relu<float>;
template class Relu<double>;

}  // namespace phri
