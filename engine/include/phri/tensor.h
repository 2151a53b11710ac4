// Matrix and vector types of the engine. Batch-major: one row per trajectory of the batch.
// The production path is float32; layers are templates instantiated for float and double
// (double for finite-difference tests).
#pragma once

#include <Eigen/Dense>
#include <complex>

namespace phri {

template <typename T>
using Matrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
template <typename T>
using Vector = Eigen::Matrix<T, Eigen::Dynamic, 1>;
template <typename T>
using RowVector = Eigen::Matrix<T, 1, Eigen::Dynamic>;

using MatrixF = Matrix<float>;
using MatrixD = Matrix<double>;
using VectorF = Vector<float>;
using VectorD = Vector<double>;
using Index = Eigen::Index;

}  // namespace phri
