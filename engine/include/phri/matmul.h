// Single-precision matrix products through oneDNN's matmul primitive (docs/performance.md#gemm):
// C = A·B or C += A·B, optionally plus a bias row, for operands given as strided views, so
// that transposes are read in place. Each Matmul caches the primitives it has built, one per
// shape and layout, so a job builds each once. One oneDNN thread per call (the engine's own
// threads run the parallel work). Not thread-safe: one Matmul per call site.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "phri/tensor.h"

namespace phri {

// A read-only [rows, cols] float view: element (i, j) at data[i·row_stride + j·col_stride].
struct MatrixView {
  const float* data = nullptr;
  Index rows = 0, cols = 0;
  Index row_stride = 0, col_stride = 1;

  MatrixView transposed() const { return {data, cols, rows, col_stride, row_stride}; }
};

// A view of a row-major Eigen matrix or block (its outer stride kept).
template <typename M>
MatrixView view_of(const M& m) {
  return {m.data(), m.rows(), m.cols(), m.outerStride(), 1};
}

class Matmul {
 public:
  Matmul();
  ~Matmul();
  // A copy starts with no cached primitive (primitives belong to the buffers they were made
  // for only through their shapes, but a cache is per call site).
  Matmul(const Matmul&);
  Matmul& operator=(const Matmul&);
  Matmul(Matmul&&) noexcept;
  Matmul& operator=(Matmul&&) noexcept;

  // c = a·b (+ bias as a row added to each row, when bias is given) when accumulate is false;
  // c += a·b when true (bias not allowed then). a is [M, K], b is [K, N], c is row-major
  // [M, N] with row stride ldc. Shapes must agree (checked with eigen_assert).
  void compute(const MatrixView& a, const MatrixView& b, float* c, Index ldc, bool accumulate,
               const float* bias = nullptr);

  // The number of primitives built so far (one per distinct shape and layout).
  size_t cached() const;

 private:
  struct Plan;
  std::vector<std::unique_ptr<Plan>> plans_;
  std::vector<float> row_;  // a strided single row of a, made dense
};

// oneDNN's name of the implementation it picked for a [m, k]·[k, n] product with row-major
// operands (for the benchmark's report), e.g. "brg:avx512_core".
std::string matmul_implementation(Index m, Index k, Index n);

}  // namespace phri
