// Central-difference gradient checks for the layer, head and network tests (in double).
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <vector>

#include "phri/rng.h"
#include "phri/tensor.h"

namespace phri::testing {

// Fills m with U(lo, hi) drawn row-major from rng.
inline void fill_uniform(MatrixD& m, Rng& rng, double lo = -1.0, double hi = 1.0) {
  for (Index i = 0; i < m.size(); ++i) m.data()[i] = rng.uniform(lo, hi);
}

inline MatrixD random_matrix(Index rows, Index cols, Rng& rng, double lo = -1.0, double hi = 1.0) {
  MatrixD m(rows, cols);
  fill_uniform(m, rng, lo, hi);
  return m;
}

// ∂f/∂p_i for every element of [data, data + n) by central differences (f(p+h) − f(p−h))/2h;
// each element is restored after its two evaluations.
inline std::vector<double> numeric_gradient(double* data, Index n, const std::function<double()>& f,
                                            double h = 1e-5) {
  std::vector<double> g(static_cast<size_t>(n));
  for (Index i = 0; i < n; ++i) {
    const double saved = data[i];
    data[i] = saved + h;
    const double up = f();
    data[i] = saved - h;
    const double down = f();
    data[i] = saved;
    g[static_cast<size_t>(i)] = (up - down) / (2 * h);
  }
  return g;
}

// max_i |a_i − n_i| / max(|a_i|, |n_i|, floor): a relative error that stays meaningful for
// entries near zero.
inline double max_relative_error(const double* analytic, const std::vector<double>& numeric,
                                 double floor = 1e-3) {
  double worst = 0;
  for (size_t i = 0; i < numeric.size(); ++i) {
    const double a = analytic[i], n = numeric[i];
    const double denom = std::max({std::abs(a), std::abs(n), floor});
    worst = std::max(worst, std::abs(a - n) / denom);
  }
  return worst;
}

// Relative error of an analytic gradient of f w.r.t. the buffer [data, data + n).
inline double gradient_error(double* data, const double* analytic, Index n,
                             const std::function<double()>& f, double h = 1e-5) {
  const std::vector<double> numeric = numeric_gradient(data, n, f, h);
  return max_relative_error(analytic, numeric);
}

// Σ_ij r_ij·y_ij: a scalar loss whose gradient w.r.t. y is r.
inline double project(const MatrixD& y, const MatrixD& r) {
  return (y.array() * r.array()).sum();
}

}  // namespace phri::testing
