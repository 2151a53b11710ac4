// Dense references for the sparse reservoir matrices in tests: the spectral radius by a full
// eigen-solve, and random sparse patterns. Header-only; for tests.
#pragma once

#include <Eigen/Eigenvalues>
#include <complex>
#include <vector>

#include "phri/reservoir.h"
#include "phri/rng.h"

namespace phri::testing {

// The entries as a dense complex matrix.
inline Eigen::MatrixXcd dense(int rows, int cols, const std::vector<SparseEntry>& entries) {
  Eigen::MatrixXcd m = Eigen::MatrixXcd::Zero(rows, cols);
  for (const auto& e : entries) m(e.row, e.col) = std::complex<double>(e.value);
  return m;
}

// The largest |eigenvalue| of the n × n matrix, from a dense solve.
inline double dense_radius(int n, const std::vector<SparseEntry>& entries) {
  Eigen::ComplexEigenSolver<Eigen::MatrixXcd> solver(dense(n, n, entries), false);
  return solver.eigenvalues().cwiseAbs().maxCoeff();
}

// Each of n × n entries present with probability p, values uniform in [-1, 1) (complex ones
// with an imaginary part as well).
inline std::vector<SparseEntry> random_entries(Rng& rng, int n, double p, bool complex) {
  std::vector<SparseEntry> entries;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      if (rng.uniform() < p) {
        const float im = complex ? float(rng.uniform(-1, 1)) : 0.0f;
        entries.push_back({i, j, cfloat(float(rng.uniform(-1, 1)), im)});
      }
    }
  }
  return entries;
}

}  // namespace phri::testing
