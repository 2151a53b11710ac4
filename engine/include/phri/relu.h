// Rectified linear unit y = max(x, 0), elementwise. Not thread-safe (keeps its output).
#pragma once

#include "phri/tensor.h"

namespace phri {

template <typename T>
class Relu {
 public:
  // Returns max(x, 0), an internal buffer valid until the next forward.
  const Matrix<T>& forward(const Eigen::Ref<const Matrix<T>>& x);
  // Writes dx = dy where the last forward's output was positive, else 0. dx has dy's shape
  // and may alias dy.
  void backward(const Eigen::Ref<const Matrix<T>>& dy, Eigen::Ref<Matrix<T>> dx) const;

 private:
  Matrix<T> y_;
};

}  // namespace phri
