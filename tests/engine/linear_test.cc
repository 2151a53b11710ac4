#include "phri/linear.h"

#include <gtest/gtest.h>

#include <cmath>

#include "engine/finite_difference.h"

namespace phri {
namespace {

using testing::gradient_error;
using testing::project;
using testing::random_matrix;

TEST(Linear, InitIsPyTorchDefaultFromTheSeed) {
  Rng rng(3), replay(3);
  Linear<double> layer(5, 4, rng);
  ASSERT_EQ(layer.weight().rows(), 4);
  ASSERT_EQ(layer.weight().cols(), 5);
  const double bound = 1.0 / std::sqrt(5.0);
  // Weight row-major, then bias, each U(−1/√in, 1/√in).
  for (Index i = 0; i < 4; ++i)
    for (Index j = 0; j < 5; ++j) EXPECT_EQ(layer.weight()(i, j), replay.uniform(-bound, bound));
  for (Index i = 0; i < 4; ++i) EXPECT_EQ(layer.bias()[i], replay.uniform(-bound, bound));
  EXPECT_TRUE(layer.weight_grad().isZero(0));
  EXPECT_TRUE(layer.bias_grad().isZero(0));
}

TEST(Linear, ForwardIsAffine) {
  Rng rng(1);
  Linear<double> layer(3, 2, rng);
  const MatrixD x = random_matrix(4, 3, rng);
  const MatrixD& y = layer.forward(x);
  for (Index b = 0; b < 4; ++b)
    for (Index o = 0; o < 2; ++o) {
      double expect = layer.bias()[o];
      for (Index i = 0; i < 3; ++i) expect += x(b, i) * layer.weight()(o, i);
      EXPECT_NEAR(y(b, o), expect, 1e-15);
    }
}

TEST(Linear, GradientsMatchFiniteDifferences) {
  Rng rng(2);
  Linear<double> layer(6, 5, rng);
  MatrixD x = random_matrix(4, 6, rng);
  const MatrixD r = random_matrix(4, 5, rng);
  auto loss = [&] { return project(layer.forward(x), r); };

  layer.forward(x);
  MatrixD dx(4, 6);
  layer.backward(r, dx);
  EXPECT_LT(gradient_error(x.data(), dx.data(), x.size(), loss), 1e-8);
  std::vector<ParameterRef<double>> params;
  layer.collect_parameters("l", params);
  for (const auto& p : params)
    EXPECT_LT(gradient_error(p.value, p.grad, p.size, loss), 1e-8) << p.name;
}

TEST(Linear, GradientsAccumulateUntilZeroGrad) {
  Rng rng(4);
  Linear<double> layer(3, 2, rng);
  const MatrixD x = random_matrix(5, 3, rng), r = random_matrix(5, 2, rng);
  layer.forward(x);
  layer.backward(r);
  const MatrixD once = layer.weight_grad();
  const VectorD once_b = layer.bias_grad();
  layer.forward(x);
  layer.backward(r);
  EXPECT_TRUE(layer.weight_grad().isApprox(2 * once, 1e-14));
  EXPECT_TRUE(layer.bias_grad().isApprox(2 * once_b, 1e-14));
  layer.zero_grad();
  EXPECT_TRUE(layer.weight_grad().isZero(0));
  EXPECT_TRUE(layer.bias_grad().isZero(0));
}

TEST(Linear, ColumnBlockInputNeedsNoCopyAndGivesTheSameResult) {
  Rng rng(5);
  Linear<double> a(3, 4, rng);
  Linear<double> b = a;
  const MatrixD wide = random_matrix(6, 7, rng);
  const MatrixD copy = wide.middleCols(2, 3);
  const MatrixD r = random_matrix(6, 4, rng);
  const MatrixD ya = a.forward(wide.middleCols(2, 3));
  const MatrixD yb = b.forward(copy);
  EXPECT_EQ(ya, yb);
  MatrixD dwide = MatrixD::Zero(6, 7), dx(6, 3);
  a.backward(r, dwide.middleCols(2, 3));
  b.backward(r, dx);
  EXPECT_EQ(a.weight_grad(), b.weight_grad());
  EXPECT_EQ(MatrixD(dwide.middleCols(2, 3)), dx);
  EXPECT_TRUE(dwide.leftCols(2).isZero(0));
  // backward_add accumulates into the input gradient.
  a.forward(wide.middleCols(2, 3));
  a.backward_add(r, dwide.middleCols(2, 3));
  EXPECT_TRUE(MatrixD(dwide.middleCols(2, 3)).isApprox(2 * dx, 1e-14));
}

TEST(Linear, TransposedInputGivesTheSameBits) {
  // Float, with batches that take Eigen's GEMM (44), small-GEMM (3) and GEMV (1) paths; the
  // transposed input is a column block of a wider plane, as a reservoir state's is.
  for (const Index batch : {44, 3, 1}) {
    Rng rng(11);
    Linear<float> a(300, 40, rng);
    Linear<float> b = a;
    const MatrixF plane = random_matrix(300, 48, rng).cast<float>();
    const MatrixF x = plane.leftCols(batch).transpose();
    const MatrixF r = random_matrix(batch, 40, rng).cast<float>();
    const MatrixF ya = a.forward_transposed(plane.leftCols(batch));
    const MatrixF yb = b.forward(x);
    EXPECT_EQ(ya, yb) << "batch " << batch;
    MatrixF dxa(batch, 300), dxb(batch, 300);
    a.backward(r, dxa);
    b.backward(r, dxb);
    EXPECT_EQ(a.weight_grad(), b.weight_grad()) << "batch " << batch;
    EXPECT_EQ(a.bias_grad(), b.bias_grad()) << "batch " << batch;
    EXPECT_EQ(dxa, dxb) << "batch " << batch;
  }
}

TEST(Linear, ParametersHavePyTorchNamesAndShapes) {
  Rng rng(6);
  Linear<float> layer(7, 3, rng);
  std::vector<ParameterRef<float>> params;
  layer.collect_parameters("dec.6", params);
  ASSERT_EQ(params.size(), 2u);
  EXPECT_EQ(params[0].name, "dec.6.weight");
  EXPECT_EQ(params[0].shape, (std::vector<int64_t>{3, 7}));
  EXPECT_EQ(params[0].size, 21);
  EXPECT_EQ(params[0].value, layer.weight().data());
  EXPECT_EQ(params[1].name, "dec.6.bias");
  EXPECT_EQ(params[1].shape, (std::vector<int64_t>{3}));
  EXPECT_EQ(params[1].grad, layer.bias_grad().data());
}

TEST(Linear, ForwardReusesItsBufferForTheSameBatch) {
  Rng rng(7);
  Linear<float> layer(4, 3, rng);
  const MatrixF x = random_matrix(5, 4, rng).cast<float>();
  const float* first = layer.forward(x).data();
  EXPECT_EQ(layer.forward(x).data(), first);
}

}  // namespace
}  // namespace phri
