#include "phri/normal.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "engine/finite_difference.h"

namespace phri {
namespace {

using testing::gradient_error;
using testing::max_relative_error;
using testing::numeric_gradient;
using testing::random_matrix;

TEST(Softplus, IsStableAndMatchesTheDefinition) {
  for (double x : {-30.0, -3.0, -0.5, 0.0, 0.7, 4.0, 25.0})
    EXPECT_NEAR(softplus(x), std::log1p(std::exp(x)), 1e-15 * std::max(1.0, x)) << x;
  EXPECT_EQ(softplus(1000.0), 1000.0);
  EXPECT_GT(softplus(-700.0), 0.0);
  EXPECT_EQ(softplus(1000.0f), 1000.0f);
  EXPECT_TRUE(std::isfinite(softplus(-1000.0f)));
  EXPECT_DOUBLE_EQ(sigmoid(0.0), 0.5);
  EXPECT_EQ(sigmoid(-1000.0), 0.0);
  EXPECT_EQ(sigmoid(1000.0), 1.0);
  for (double x : {-20.0, -1.0, 0.3, 5.0}) {
    const double h = 1e-5;
    EXPECT_NEAR(sigmoid(x), (softplus(x + h) - softplus(x - h)) / (2 * h), 1e-9);
  }
  EXPECT_DOUBLE_EQ(scale_from_raw(0.0), std::log(2.0) + 1e-3);
}

TEST(Normal, LogProbAtHandComputedPoints) {
  MatrixD head(2, 4), x(2, 2);
  // Row 0: N(1; 0.5, softplus(0)+1e-3) + N(-2; 0.25, softplus(-1.5)+1e-3), row 1: first term
  // only (second dimension at its mean with raw chosen so σ = 1).
  head << 0.5, 0.25, 0.0, -1.5,  //
      0.5, 3.0, 0.0, std::log(std::exp(1.0 - 1e-3) - 1.0);
  x << 1.0, -2.0,  //
      1.0, 3.0;
  VectorD out(2);
  normal_log_prob<double>(head, x, out);
  EXPECT_NEAR(out[0], -61.91608437301029, 1e-12);
  EXPECT_NEAR(out[1], -0.8132893168451553 - 0.5 * std::log(2 * M_PI), 1e-12);
  MatrixD scale(2, 2);
  normal_scale<double>(head, scale);
  EXPECT_NEAR(scale(1, 1), 1.0, 1e-14);
}

struct Heads {
  MatrixD q, p, x, eps;
  explicit Heads(uint64_t seed, Index rows = 3, Index d = 4) {
    Rng rng(seed);
    q = random_matrix(rows, 2 * d, rng, -1.5, 1.5);
    p = random_matrix(rows, 2 * d, rng, -1.5, 1.5);
    x = random_matrix(rows, d, rng, -2, 2);
    eps = random_matrix(rows, d, rng, -2, 2);
  }
};

TEST(Normal, LogProbGradientsMatchFiniteDifferences) {
  Heads h(1);
  const double weight = 0.7;
  MatrixD dhead = MatrixD::Zero(3, 8), dx = MatrixD::Zero(3, 4);
  normal_log_prob_backward<double>(h.q, h.x, weight, dhead, dx);
  VectorD out(3);
  auto loss = [&] {
    normal_log_prob<double>(h.q, h.x, out);
    return weight * out.sum();
  };
  EXPECT_LT(gradient_error(h.q.data(), dhead.data(), h.q.size(), loss), 1e-7);
  EXPECT_LT(gradient_error(h.x.data(), dx.data(), h.x.size(), loss), 1e-7);
  // The overload without dx gives the same head gradient, and both add.
  MatrixD again = dhead;
  normal_log_prob_backward<double>(h.q, h.x, weight, again);
  EXPECT_TRUE(again.isApprox(2 * dhead, 1e-15));
}

TEST(Normal, SampleIsMeanPlusScaledNoiseAndBackpropagates) {
  Heads h(2);
  MatrixD x(3, 4);
  normal_sample<double>(h.q, h.eps, x);
  for (Index b = 0; b < 3; ++b)
    for (Index j = 0; j < 4; ++j)
      EXPECT_DOUBLE_EQ(x(b, j), h.q(b, j) + scale_from_raw(h.q(b, 4 + j)) * h.eps(b, j));
  Rng rng(3);
  const MatrixD r = random_matrix(3, 4, rng);
  MatrixD dhead = MatrixD::Zero(3, 8);
  normal_sample_backward<double>(h.q, h.eps, r, dhead);
  auto loss = [&] {
    normal_sample<double>(h.q, h.eps, x);
    return testing::project(x, r);
  };
  EXPECT_LT(gradient_error(h.q.data(), dhead.data(), h.q.size(), loss), 1e-8);
}

TEST(Normal, KlOfIdenticalDistributionsIsZero) {
  Heads h(4);
  VectorD out(3);
  normal_kl<double>(h.q, h.q, out);
  EXPECT_LT(out.cwiseAbs().maxCoeff(), 1e-15);
  MatrixD dq = MatrixD::Zero(3, 8), dp = MatrixD::Zero(3, 8);
  normal_kl_backward<double>(h.q, h.q, 1.0, dq, dp);
  EXPECT_LT(dq.cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT(dp.cwiseAbs().maxCoeff(), 1e-15);
}

TEST(Normal, KlAtAHandComputedPoint) {
  MatrixD q(1, 2), p(1, 2);
  q << 0.3, 0.2;
  p << -0.1, -0.4;
  VectorD out(1);
  normal_kl<double>(q, p, out);
  EXPECT_NEAR(out[0], 0.5700498257166622, 1e-14);
  normal_kl<double>(p, q, out);  // KL is not symmetric
  EXPECT_GT(std::abs(out[0] - 0.5700498257166622), 1e-3);
}

TEST(Normal, KlGradientsMatchFiniteDifferencesInAllFourArguments) {
  Heads h(5);  // μq, σq, μp, σp all different
  const double weight = 1.3;
  MatrixD dq = MatrixD::Zero(3, 8), dp = MatrixD::Zero(3, 8);
  normal_kl_backward<double>(h.q, h.p, weight, dq, dp);
  VectorD out(3);
  auto loss = [&] {
    normal_kl<double>(h.q, h.p, out);
    return weight * out.sum();
  };
  EXPECT_LT(gradient_error(h.q.data(), dq.data(), h.q.size(), loss), 1e-7);
  EXPECT_LT(gradient_error(h.p.data(), dp.data(), h.p.size(), loss), 1e-7);
  // Dropping the −1/σq term of ∂KL/∂σq is caught.
  const std::vector<double> numeric = numeric_gradient(h.q.data(), h.q.size(), loss);
  MatrixD wrong = dq;
  for (Index b = 0; b < 3; ++b)
    for (Index j = 0; j < 4; ++j)
      wrong(b, 4 + j) += weight * sigmoid(h.q(b, 4 + j)) / scale_from_raw(h.q(b, 4 + j));
  EXPECT_GT(max_relative_error(wrong.data(), numeric), 1e-2);
}

TEST(Normal, FloatAgreesWithDouble) {
  Heads h(6);
  const MatrixF qf = h.q.cast<float>(), pf = h.p.cast<float>();
  VectorD kd(3);
  VectorF kf(3);
  normal_kl<double>(h.q, h.p, kd);
  normal_kl<float>(qf, pf, kf);
  EXPECT_TRUE(kf.cast<double>().isApprox(kd, 1e-5));
  MatrixF dq = MatrixF::Zero(3, 8), dp = MatrixF::Zero(3, 8);
  MatrixD dqd = MatrixD::Zero(3, 8), dpd = MatrixD::Zero(3, 8);
  normal_kl_backward<float>(qf, pf, 1.0f, dq, dp);
  normal_kl_backward<double>(h.q, h.p, 1.0, dqd, dpd);
  EXPECT_TRUE(dq.cast<double>().isApprox(dqd, 1e-5));
}

}  // namespace
}  // namespace phri
