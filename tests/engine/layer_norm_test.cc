#include "phri/layer_norm.h"

#include <gtest/gtest.h>

#include <cmath>

#include "engine/finite_difference.h"

namespace phri {
namespace {

using testing::gradient_error;
using testing::max_relative_error;
using testing::numeric_gradient;
using testing::project;
using testing::random_matrix;

TEST(LayerNorm, StartsAtWeightOneBiasZero) {
  LayerNorm<float> norm(5);
  EXPECT_EQ(norm.dim(), 5);
  EXPECT_TRUE(norm.weight().isOnes(0));
  EXPECT_TRUE(norm.bias().isZero(0));
  std::vector<ParameterRef<float>> params;
  norm.collect_parameters("enc_s.1", params);
  ASSERT_EQ(params.size(), 2u);
  EXPECT_EQ(params[0].name, "enc_s.1.weight");
  EXPECT_EQ(params[1].name, "enc_s.1.bias");
  EXPECT_EQ(params[1].shape, (std::vector<int64_t>{5}));
}

TEST(LayerNorm, MatchesAHandComputedRow) {
  LayerNorm<double> norm(4);
  norm.weight() << 1, 2, 0.5, -1;
  norm.bias() << 0, 1, 0, 2;
  MatrixD x(1, 4);
  x << 1, 2, 3, 6;
  // mean 3, deviations (−2, −1, 0, 3), biased variance 14/4 = 3.5.
  const double sigma = std::sqrt(3.5 + 1e-5);
  const MatrixD& y = norm.forward(x);
  EXPECT_NEAR(y(0, 0), -2 / sigma, 1e-14);
  EXPECT_NEAR(y(0, 1), 2 * (-1 / sigma) + 1, 1e-14);
  EXPECT_NEAR(y(0, 2), 0.0, 1e-14);
  EXPECT_NEAR(y(0, 3), -(3 / sigma) + 2, 1e-14);
}

TEST(LayerNorm, NormalizesEveryRow) {
  Rng rng(1);
  LayerNorm<double> norm(50);
  const MatrixD x = random_matrix(3, 50, rng, -5, 7);
  const MatrixD& y = norm.forward(x);
  for (Index b = 0; b < 3; ++b) {
    EXPECT_NEAR(y.row(b).mean(), 0.0, 1e-13);
    const double var = (y.row(b).array() - y.row(b).mean()).square().mean();
    EXPECT_NEAR(var, 1.0, 1e-5);  // var/(var + eps)
  }
}

struct Fixture {
  LayerNorm<double> norm{7};
  MatrixD x, r;
  Fixture() {
    Rng rng(2);
    x = random_matrix(4, 7, rng, -2, 2);
    r = random_matrix(4, 7, rng);
    // Non-trivial affine parameters, so that every term of the backward rule matters.
    norm.weight() = random_matrix(7, 1, rng, 0.5, 2.0);
    norm.bias() = random_matrix(7, 1, rng);
  }
  double loss() { return project(norm.forward(x), r); }
};

TEST(LayerNorm, GradientsMatchFiniteDifferences) {
  Fixture f;
  f.norm.forward(f.x);
  MatrixD dx(4, 7);
  f.norm.backward(f.r, dx);
  auto loss = [&] { return f.loss(); };
  EXPECT_LT(gradient_error(f.x.data(), dx.data(), f.x.size(), loss), 1e-7);
  std::vector<ParameterRef<double>> params;
  f.norm.collect_parameters("n", params);
  for (const auto& p : params)
    EXPECT_LT(gradient_error(p.value, p.grad, p.size, loss), 1e-7) << p.name;
}

TEST(LayerNorm, BackwardMayWriteOverItsInputGradient) {
  Fixture f;
  f.norm.forward(f.x);
  MatrixD dx(4, 7);
  f.norm.backward(f.r, dx);
  MatrixD in_place = f.r;
  f.norm.zero_grad();
  f.norm.backward(in_place, in_place);
  EXPECT_TRUE(in_place.isApprox(dx, 1e-15));
}

// The check is tight enough to notice a dropped term: the rule without either of its two
// mean corrections fails it by orders of magnitude.
TEST(LayerNorm, FiniteDifferenceCheckCatchesADroppedTerm) {
  Fixture f;
  auto loss = [&] { return f.loss(); };
  const std::vector<double> numeric = numeric_gradient(f.x.data(), f.x.size(), loss);
  const Index n = 7;
  MatrixD no_mean(4, n), no_projection(4, n);
  for (Index b = 0; b < 4; ++b) {
    const auto x = f.x.row(b).array();
    const double mean = x.mean();
    const double inv_std = 1 / std::sqrt((x - mean).square().mean() + 1e-5);
    const Eigen::ArrayXXd xhat = (x - mean) * inv_std;
    const Eigen::ArrayXXd g = f.r.row(b).array() * f.norm.weight().transpose().array();
    no_mean.row(b) = (inv_std * (g - xhat * (g * xhat).mean())).matrix();
    no_projection.row(b) = (inv_std * (g - g.mean())).matrix();
  }
  EXPECT_GT(max_relative_error(no_mean.data(), numeric), 1e-2);
  EXPECT_GT(max_relative_error(no_projection.data(), numeric), 1e-2);
}

// With the ReLU fused in: the output and gradient of LayerNorm, then ReLU, as two layers.
TEST(LayerNorm, WithReluIsLayerNormThenRelu) {
  Fixture f;
  LayerNorm<double> fused = LayerNorm<double>::with_relu(7);
  fused.weight() = f.norm.weight();
  fused.bias() = f.norm.bias();
  const MatrixD y = f.norm.forward(f.x);
  const MatrixD relu = y.cwiseMax(0.0);
  ASSERT_TRUE((y.array() < 0).any() && (y.array() > 0).any());
  EXPECT_EQ(fused.forward(f.x), relu);
  // The gradient at the ReLU's output, masked where y ≤ 0 (PyTorch's gradient at 0 is 0).
  const MatrixD masked = (y.array() > 0).select(f.r, 0.0);
  MatrixD expect(4, 7), dx(4, 7);
  f.norm.backward(masked, expect);
  fused.backward(f.r, dx);
  EXPECT_EQ(dx, expect);
  EXPECT_EQ(fused.weight_grad(), f.norm.weight_grad());
  EXPECT_EQ(fused.bias_grad(), f.norm.bias_grad());
  MatrixD in_place = f.r;
  fused.zero_grad();
  fused.backward(in_place, in_place);
  EXPECT_EQ(in_place, expect);
}

TEST(LayerNorm, WithReluGradientsMatchFiniteDifferences) {
  Fixture f;
  LayerNorm<double> fused = LayerNorm<double>::with_relu(7);
  fused.weight() = f.norm.weight();
  fused.bias() = f.norm.bias();
  fused.forward(f.x);
  MatrixD dx(4, 7);
  fused.backward(f.r, dx);
  auto loss = [&] { return project(fused.forward(f.x), f.r); };
  EXPECT_LT(gradient_error(f.x.data(), dx.data(), f.x.size(), loss), 1e-7);
  std::vector<ParameterRef<double>> params;
  fused.collect_parameters("n", params);
  for (const auto& p : params)
    EXPECT_LT(gradient_error(p.value, p.grad, p.size, loss), 1e-7) << p.name;
}

TEST(LayerNorm, FloatAgreesWithDouble) {
  Fixture f;
  LayerNorm<float> nf(7);
  nf.weight() = f.norm.weight().cast<float>();
  nf.bias() = f.norm.bias().cast<float>();
  const MatrixF xf = f.x.cast<float>();
  EXPECT_TRUE(nf.forward(xf).cast<double>().isApprox(f.norm.forward(f.x), 1e-5));
}

}  // namespace
}  // namespace phri
