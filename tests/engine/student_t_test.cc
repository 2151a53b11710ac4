#include "phri/student_t.h"

#include <gtest/gtest.h>

#include <boost/math/special_functions/digamma.hpp>
#include <cmath>

#include "engine/finite_difference.h"
#include "phri/normal.h"

namespace phri {
namespace {

using testing::gradient_error;
using testing::max_relative_error;
using testing::numeric_gradient;
using testing::random_matrix;

TEST(StudentT, LogGammaMatchesTheLibrary) {
  for (double x : {1e-8, 0.01, 0.3, 0.5, 0.999, 1.0, 1.5, 2.0, 2.5, 3.7, 9.99, 10.0, 55.5, 1e4}) {
    const double expect = std::lgamma(x);
    EXPECT_NEAR(log_gamma(x), expect, 1e-14 * std::max(1.0, std::abs(expect))) << x;
  }
  EXPECT_NEAR(log_gamma(0.5), 0.5 * std::log(M_PI), 4e-15);
}

TEST(StudentT, DigammaMatchesBoost) {
  for (double x : {1e-6, 0.05, 0.5, 1.0, 1.25, 2.0, 4.5, 9.5, 10.0, 31.0, 1e5}) {
    const double expect = boost::math::digamma(x);
    EXPECT_NEAR(digamma(x), expect, 1e-14 * std::max(1.0, std::abs(expect))) << x;
  }
  EXPECT_NEAR(digamma(1.0), -0.57721566490153286, 1e-15);
}

TEST(StudentT, LogProbAtAHandComputedPoint) {
  MatrixD head(1, 3), x(1, 1);
  head << 0.2, 0.5, 0.3;
  x << 1.1;
  VectorD out(1);
  student_t_log_prob<double>(head, x, out);
  EXPECT_NEAR(out[0], -1.5628925159067717, 1e-13);
  EXPECT_DOUBLE_EQ(dof_from_raw(0.0), 1 + std::log(2.0));
}

TEST(StudentT, LimitsAreCauchyAndNormal) {
  // ν → 1: Cauchy, ln p = −ln(πσ(1 + z²)).
  MatrixD head(1, 3), x(1, 1);
  head << -0.4, 1.2, -60.0;
  x << 0.9;
  VectorD out(1);
  student_t_log_prob<double>(head, x, out);
  const double sigma = scale_from_raw(1.2), z = (0.9 + 0.4) / sigma;
  EXPECT_NEAR(out[0], -std::log(M_PI * sigma * (1 + z * z)), 1e-12);
  // ν → ∞: Normal.
  head(0, 2) = 1e7;
  student_t_log_prob<double>(head, x, out);
  MatrixD normal_head(1, 2);
  normal_head << -0.4, 1.2;
  VectorD normal_out(1);
  normal_log_prob<double>(normal_head, x, normal_out);
  EXPECT_NEAR(out[0], normal_out[0], 1e-6);
}

// The heads evaluate in vectorized chunks with a fixed recurrence shift; compare them with the
// scalar formulas (std::lgamma, Boost's digamma) over a wide range of parameters, with row
// lengths that are not a multiple of the chunk.
TEST(StudentT, VectorizedHeadMatchesScalarFormulas) {
  Rng rng(7);
  const Index rows = 5, d = 37;
  MatrixD head = random_matrix(rows, 3 * d, rng, -8, 8), x = random_matrix(rows, d, rng, -20, 20);
  head.rightCols(d) = random_matrix(rows, d, rng, -12, 40);
  VectorD out(rows);
  student_t_log_prob<double>(head, x, out);
  MatrixD dhead = MatrixD::Zero(rows, 3 * d);
  student_t_log_prob_backward<double>(head, x, 1.0, dhead);
  for (Index b = 0; b < rows; ++b) {
    double sum = 0;
    for (Index j = 0; j < d; ++j) {
      const double sigma = scale_from_raw(head(b, d + j)), nu = dof_from_raw(head(b, 2 * d + j));
      const double z = (x(b, j) - head(b, j)) / sigma, q = nu + z * z;
      sum += std::lgamma(0.5 * (nu + 1)) - std::lgamma(0.5 * nu) - 0.5 * std::log(nu * M_PI) -
             std::log(sigma) - 0.5 * (nu + 1) * std::log1p(z * z / nu);
      const double d_nu =
          0.5 * (boost::math::digamma(0.5 * (nu + 1)) - boost::math::digamma(0.5 * nu)) - 0.5 / nu -
          0.5 * std::log1p(z * z / nu) + 0.5 * (nu + 1) * z * z / (nu * q);
      const double expect = d_nu * sigmoid(head(b, 2 * d + j));
      EXPECT_NEAR(dhead(b, 2 * d + j), expect, 1e-12 * std::max(1e-3, std::abs(expect)))
          << b << "," << j << " nu " << nu;
      const double d_loc = (nu + 1) * z / (sigma * q);
      EXPECT_NEAR(dhead(b, j), d_loc, 1e-13 * std::max(1.0, std::abs(d_loc)));
    }
    EXPECT_NEAR(out[b], sum, 1e-12 * std::abs(sum));
  }
}

struct Fixture {
  MatrixD head, x;
  double weight = -0.8;
  Fixture() {
    Rng rng(1);
    head = random_matrix(3, 12, rng, -1.5, 1.5);
    // Small ν (raw dof well below 0: ν ≈ 1.05 … 1.6), where the dof terms matter most.
    head.rightCols(4) = random_matrix(3, 4, rng, -3, 0);
    x = random_matrix(3, 4, rng, -3, 3);
  }
  double loss() {
    VectorD out(3);
    student_t_log_prob<double>(head, x, out);
    return weight * out.sum();
  }
};

TEST(StudentT, GradientsMatchFiniteDifferences) {
  Fixture f;
  MatrixD dhead = MatrixD::Zero(3, 12), dx = MatrixD::Zero(3, 4);
  student_t_log_prob_backward<double>(f.head, f.x, f.weight, dhead, dx);
  auto loss = [&] { return f.loss(); };
  EXPECT_LT(gradient_error(f.head.data(), dhead.data(), f.head.size(), loss), 1e-7);
  EXPECT_LT(gradient_error(f.x.data(), dx.data(), f.x.size(), loss), 1e-7);
  MatrixD again = dhead;
  student_t_log_prob_backward<double>(f.head, f.x, f.weight, again);
  EXPECT_TRUE(again.isApprox(2 * dhead, 1e-15));
}

TEST(StudentT, FiniteDifferenceCheckCatchesADroppedDofTerm) {
  Fixture f;
  MatrixD dhead = MatrixD::Zero(3, 12);
  student_t_log_prob_backward<double>(f.head, f.x, f.weight, dhead);
  auto loss = [&] { return f.loss(); };
  const std::vector<double> numeric = numeric_gradient(f.head.data(), f.head.size(), loss);
  // Without the −1/(2ν) of ½·ln(νπ):
  MatrixD wrong = dhead;
  for (Index b = 0; b < 3; ++b)
    for (Index j = 0; j < 4; ++j) {
      const double raw = f.head(b, 8 + j);
      wrong(b, 8 + j) += f.weight * 0.5 / dof_from_raw(raw) * sigmoid(raw);
    }
  EXPECT_GT(max_relative_error(wrong.data(), numeric), 1e-2);
}

TEST(StudentT, FloatAgreesWithDouble) {
  Fixture f;
  const MatrixF hf = f.head.cast<float>(), xf = f.x.cast<float>();
  VectorF of(3);
  VectorD od(3);
  student_t_log_prob<float>(hf, xf, of);
  student_t_log_prob<double>(f.head, f.x, od);
  EXPECT_TRUE(of.cast<double>().isApprox(od, 1e-5));
  MatrixF gf = MatrixF::Zero(3, 12);
  MatrixD gd = MatrixD::Zero(3, 12);
  student_t_log_prob_backward<float>(hf, xf, -0.8f, gf);
  student_t_log_prob_backward<double>(f.head, f.x, -0.8, gd);
  EXPECT_TRUE(gf.cast<double>().isApprox(gd, 1e-5));
}

// The one-pass loss and gradient of training gives the very numbers of the two separate calls,
// over rows longer than one chunk of lanes.
TEST(StudentT, LogProbAndBackwardIsBothCallsExactly) {
  Rng rng(7);
  const Index d = 20;
  const MatrixF head = random_matrix(5, 3 * d, rng, -2, 2).cast<float>();
  const MatrixF x = random_matrix(5, d, rng, -3, 3).cast<float>();
  VectorF out_apart(5), out_fused(5);
  MatrixF grad_apart = MatrixF::Constant(5, 3 * d, 0.25f), grad_fused = grad_apart;
  student_t_log_prob<float>(head, x, out_apart);
  student_t_log_prob_backward<float>(head, x, -0.7f, grad_apart);
  student_t_log_prob_and_backward<float>(head, x, out_fused, -0.7f, grad_fused);
  for (Index b = 0; b < 5; ++b) EXPECT_EQ(out_fused[b], out_apart[b]) << b;
  for (Index i = 0; i < grad_apart.size(); ++i)
    EXPECT_EQ(grad_fused.data()[i], grad_apart.data()[i]) << i;
}

}  // namespace
}  // namespace phri
