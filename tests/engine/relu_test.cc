// GCC 12 reports false -W(maybe-)uninitialized inside its AVX-512 intrinsics when Eigen's
// kernels are inlined here; the pragmas must precede every include to reach them.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"

#include "phri/relu.h"

#include <gtest/gtest.h>

#include "engine/finite_difference.h"

namespace phri {
namespace {

TEST(Relu, ForwardAndBackward) {
  Relu<double> relu;
  MatrixD x(2, 3);
  x << -1, 0.5, 0, 2, -3, 1e-9;
  MatrixD expect(2, 3);
  expect << 0, 0.5, 0, 2, 0, 1e-9;
  EXPECT_EQ(relu.forward(x), expect);
  MatrixD dy(2, 3);
  dy << 1, 2, 3, 4, 5, 6;
  MatrixD dx(2, 3), mask(2, 3);
  mask << 0, 2, 0, 4, 0, 6;  // the gradient at 0 is taken as 0, as in PyTorch
  relu.backward(dy, dx);
  EXPECT_EQ(dx, mask);
  relu.backward(dy, dy);  // in place
  EXPECT_EQ(dy, mask);
}

TEST(Relu, GradientMatchesFiniteDifferencesAwayFromTheKink) {
  Rng rng(1);
  Relu<double> relu;
  MatrixD x = testing::random_matrix(3, 5, rng);
  const MatrixD r = testing::random_matrix(3, 5, rng);
  relu.forward(x);
  MatrixD dx(3, 5);
  relu.backward(r, dx);
  auto loss = [&] { return testing::project(relu.forward(x), r); };
  EXPECT_LT(testing::gradient_error(x.data(), dx.data(), x.size(), loss), 1e-9);
}

}  // namespace
}  // namespace phri
