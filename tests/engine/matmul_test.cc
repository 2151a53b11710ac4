#include "phri/matmul.h"

#include <gtest/gtest.h>

#include <cmath>

#include "phri/rng.h"

namespace phri {
namespace {

MatrixF random_matrix(Index rows, Index cols, Rng& rng) {
  MatrixF m(rows, cols);
  for (Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(rng.uniform(-1, 1));
  return m;
}

// Checks c against a triple loop in double over the views: each entry within 1e-6 of the sum
// of |a_ik·b_kj| (float rounding of a K-term sum in any order stays far below that).
void expect_product(const MatrixView& a, const MatrixView& b, const MatrixF& c,
                    const MatrixF& before, bool accumulate, const float* bias) {
  for (Index i = 0; i < a.rows; ++i) {
    for (Index j = 0; j < b.cols; ++j) {
      double sum = 0, scale = 0;
      for (Index k = 0; k < a.cols; ++k) {
        const double x = a.data[i * a.row_stride + k * a.col_stride];
        const double y = b.data[k * b.row_stride + j * b.col_stride];
        sum += x * y;
        scale += std::abs(x * y);
      }
      if (accumulate) sum += before(i, j);
      if (bias != nullptr) sum += bias[j];
      ASSERT_NEAR(c(i, j), sum, 1e-6 * (scale + 1)) << "entry (" << i << ", " << j << ")";
    }
  }
}

// The model's products at the paper's sizes (batch 44, N = 1000 and 2000 for CRC's real and
// imaginary parts, H = 100, F = 16, obs 60, act 3, state 3) and the quick preset's (N = 200,
// H = 64), each as the layer computes it: the forward x·Wᵀ (+ bias; x read in place from a
// neuron-major plane for feat_s and feat_a), the input gradient dy·W (= and +=) and the
// weight gradient dyᵀ·x (+=).
struct Shape {
  Index batch, in, out;
  bool plane;  // x is a column block of a wider neuron-major plane
};
const Shape kShapes[] = {
    {44, 1000, 100, true}, {44, 2000, 100, true}, {44, 100, 100, false}, {44, 100, 16, false},
    {44, 76, 100, false},  {44, 19, 100, false},  {44, 6, 100, false},   {44, 100, 6, false},
    {44, 3, 100, false},   {44, 100, 180, false}, {44, 200, 64, true},   {44, 64, 64, false},
    {24, 1000, 100, true}, {1, 2000, 100, true},  {3, 100, 100, false},
};

TEST(Matmul, MatchesATripleLoopAtTheModelsShapes) {
  Rng rng(3);
  for (const Shape& s : kShapes) {
    SCOPED_TRACE(testing::Message() << "batch " << s.batch << ", " << s.in << " -> " << s.out);
    const MatrixF w = random_matrix(s.out, s.in, rng);
    const MatrixF bias = random_matrix(1, s.out, rng);
    const MatrixF plane = random_matrix(s.in, s.batch + 5, rng);  // neuron-major, wider
    const MatrixF dense = random_matrix(s.batch, s.in, rng);
    const MatrixView x = s.plane ? view_of(plane.leftCols(s.batch)).transposed() : view_of(dense);
    const MatrixF dy = random_matrix(s.batch, s.out, rng);
    Matmul forward, input_grad, weight_grad;

    MatrixF y(s.batch, s.out);
    forward.compute(x, view_of(w).transposed(), y.data(), y.cols(), false, bias.data());
    expect_product(x, view_of(w).transposed(), y, y, false, bias.data());

    MatrixF dx = random_matrix(s.batch, s.in, rng);
    const MatrixF dx_before = dx;
    input_grad.compute(view_of(dy), view_of(w), dx.data(), dx.cols(), true);
    expect_product(view_of(dy), view_of(w), dx, dx_before, true, nullptr);
    input_grad.compute(view_of(dy), view_of(w), dx.data(), dx.cols(), false);
    expect_product(view_of(dy), view_of(w), dx, dx, false, nullptr);

    MatrixF dw = random_matrix(s.out, s.in, rng);
    const MatrixF dw_before = dw;
    weight_grad.compute(view_of(dy).transposed(), x, dw.data(), dw.cols(), true);
    expect_product(view_of(dy).transposed(), x, dw, dw_before, true, nullptr);
  }
}

TEST(Matmul, WritesIntoABlockOfAWiderMatrix) {
  Rng rng(4);
  const MatrixF a = random_matrix(5, 7, rng), b = random_matrix(7, 3, rng);
  MatrixF wide = MatrixF::Constant(5, 9, 42.0f);
  Matmul product;
  product.compute(view_of(a), view_of(b), wide.data() + 2, wide.cols(), false);
  const MatrixF expected = (a.cast<double>() * b.cast<double>()).cast<float>();
  EXPECT_TRUE(MatrixF(wide.middleCols(2, 3)).isApprox(expected, 1e-5f));
  EXPECT_TRUE((wide.leftCols(2).array() == 42.0f).all());
  EXPECT_TRUE((wide.rightCols(4).array() == 42.0f).all());
}

TEST(Matmul, BuildsOnePrimitivePerShapeAndLayout) {
  Rng rng(5);
  const MatrixF a = random_matrix(4, 6, rng), b = random_matrix(6, 3, rng);
  const MatrixF a2 = random_matrix(2, 6, rng);
  MatrixF c(4, 3);
  Matmul product;
  for (int r = 0; r < 3; ++r) product.compute(view_of(a), view_of(b), c.data(), 3, false);
  EXPECT_EQ(product.cached(), 1u);
  product.compute(view_of(a), view_of(b), c.data(), 3, true);    // another kind of write
  product.compute(view_of(a2), view_of(b), c.data(), 3, false);  // another batch
  EXPECT_EQ(product.cached(), 3u);
  const Matmul copy = product;  // a copy starts empty and still computes
  EXPECT_EQ(copy.cached(), 0u);
}

TEST(Matmul, AStridedSingleRowGivesTheBitsOfADenseOne) {
  Rng rng(6);
  const MatrixF plane = random_matrix(300, 8, rng);
  const MatrixF row = plane.leftCols(1).transpose();
  const MatrixF w = random_matrix(40, 300, rng);
  MatrixF ya(1, 40), yb(1, 40);
  Matmul a, b;
  a.compute(view_of(plane.leftCols(1)).transposed(), view_of(w).transposed(), ya.data(), 40, false);
  b.compute(view_of(row), view_of(w).transposed(), yb.data(), 40, false);
  EXPECT_EQ(ya, yb);
}

TEST(Matmul, AnEmptySumLeavesTheBiasOrTheAccumulator) {
  const MatrixF a(2, 0), b(0, 3);
  const MatrixF bias = MatrixF::Constant(1, 3, 1.5f);
  MatrixF c = MatrixF::Constant(2, 3, 7.0f);
  Matmul product;
  product.compute(view_of(a), view_of(b), c.data(), 3, true);
  EXPECT_TRUE((c.array() == 7.0f).all());
  product.compute(view_of(a), view_of(b), c.data(), 3, false, bias.data());
  EXPECT_TRUE((c.array() == 1.5f).all());
}

}  // namespace
}  // namespace phri
