#include "phri/fcn.h"

#include <gtest/gtest.h>

#include "engine/finite_difference.h"

namespace phri {
namespace {

using testing::gradient_error;
using testing::project;
using testing::random_matrix;

TEST(Fcn, ParametersFollowNnSequentialNames) {
  Rng rng(1);
  Fcn<float> net(10, 6, 4, rng);
  EXPECT_EQ(net.in_dim(), 10);
  EXPECT_EQ(net.hidden_dim(), 6);
  EXPECT_EQ(net.out_dim(), 4);
  std::vector<ParameterRef<float>> params;
  net.collect_parameters("prior_s", params);
  const std::vector<std::pair<std::string, std::vector<int64_t>>> expect = {
      {"prior_s.0.weight", {6, 10}}, {"prior_s.0.bias", {6}},      {"prior_s.1.weight", {6}},
      {"prior_s.1.bias", {6}},       {"prior_s.3.weight", {6, 6}}, {"prior_s.3.bias", {6}},
      {"prior_s.4.weight", {6}},     {"prior_s.4.bias", {6}},      {"prior_s.6.weight", {4, 6}},
      {"prior_s.6.bias", {4}}};
  ASSERT_EQ(params.size(), expect.size());
  for (size_t i = 0; i < expect.size(); ++i) {
    EXPECT_EQ(params[i].name, expect[i].first);
    EXPECT_EQ(params[i].shape, expect[i].second);
  }
  EXPECT_EQ(parameter_count(params), 6 * 10 + 6 + 12 + 36 + 6 + 12 + 24 + 4);
}

TEST(Fcn, InitDrawsLayersInModuleOrder) {
  Rng a(9), b(9);
  Fcn<double> net(5, 4, 3, a);
  Linear<double> l0(5, 4, b), l3(4, 4, b), l6(4, 3, b);
  EXPECT_EQ(net.linear0().weight(), l0.weight());
  EXPECT_EQ(net.linear3().bias(), l3.bias());
  EXPECT_EQ(net.linear6().weight(), l6.weight());
  EXPECT_TRUE(net.norm1().weight().isOnes(0));
  EXPECT_TRUE(net.norm4().bias().isZero(0));
}

struct Fixture {
  Rng rng{2};
  Fcn<double> net{6, 8, 5, rng};
  MatrixD x, r;
  Fixture() {
    x = random_matrix(3, 6, rng, -2, 2);
    r = random_matrix(3, 5, rng);
    // Non-trivial LayerNorm parameters so that their gradients are exercised too.
    for (LayerNorm<double>* n : {&net.norm1(), &net.norm4()}) {
      n->weight() = random_matrix(8, 1, rng, 0.5, 1.5);
      n->bias() = random_matrix(8, 1, rng, -0.5, 0.5);
    }
  }
  double loss() { return project(net.forward(x), r); }
};

TEST(Fcn, GradientsMatchFiniteDifferences) {
  Fixture f;
  f.net.forward(f.x);
  MatrixD dx(3, 6);
  f.net.backward(f.r, dx);
  auto loss = [&] { return f.loss(); };
  EXPECT_LT(gradient_error(f.x.data(), dx.data(), f.x.size(), loss), 1e-6);
  std::vector<ParameterRef<double>> params;
  f.net.collect_parameters("m", params);
  for (const auto& p : params)
    EXPECT_LT(gradient_error(p.value, p.grad, p.size, loss), 1e-6) << p.name;
}

TEST(Fcn, BackwardVariantsAgree) {
  Fixture f;
  f.net.forward(f.x);
  MatrixD dx(3, 6);
  f.net.backward(f.r, dx);
  std::vector<ParameterRef<double>> params;
  f.net.collect_parameters("m", params);
  std::vector<MatrixD> with_dx;
  for (const auto& p : params) with_dx.push_back(Eigen::Map<MatrixD>(p.grad, 1, p.size));

  f.net.zero_grad();
  f.net.backward(f.r);  // no input gradient
  for (size_t i = 0; i < params.size(); ++i)
    EXPECT_EQ(Eigen::Map<MatrixD>(params[i].grad, 1, params[i].size), with_dx[i]);

  MatrixD acc = dx;
  f.net.backward_add(f.r, acc);
  EXPECT_TRUE(acc.isApprox(2 * dx, 1e-14));
  for (size_t i = 0; i < params.size(); ++i)
    EXPECT_TRUE(Eigen::Map<MatrixD>(params[i].grad, 1, params[i].size).isApprox(2 * with_dx[i]));
}

TEST(Fcn, ConcatenatedInputAsABlock) {
  Fixture f;
  Fcn<double> copy = f.net;
  MatrixD wide = MatrixD::Zero(3, 9);
  wide.middleCols(1, 6) = f.x;
  const MatrixD y_block = f.net.forward(wide.middleCols(1, 6));
  EXPECT_EQ(y_block, copy.forward(f.x));
  MatrixD dwide = MatrixD::Zero(3, 9), dx(3, 6);
  f.net.backward(f.r, dwide.middleCols(1, 6));
  copy.backward(f.r, dx);
  // Same values; the GEMM kernel may round differently for a strided destination.
  EXPECT_TRUE(MatrixD(dwide.middleCols(1, 6)).isApprox(dx, 1e-14));
  EXPECT_TRUE(dwide.leftCols(1).isZero(0));
}

TEST(Fcn, FloatAgreesWithDouble) {
  Rng a(4), b(4);
  Fcn<double> nd(12, 16, 3, a);
  Fcn<float> nf(12, 16, 3, b);
  Rng data(5);
  const MatrixD x = random_matrix(7, 12, data);
  const MatrixD r = random_matrix(7, 3, data);
  const MatrixF xf = x.cast<float>();
  EXPECT_TRUE(nf.forward(xf).cast<double>().isApprox(nd.forward(x), 1e-5));
  MatrixD dxd(7, 12);
  MatrixF dxf(7, 12);
  nd.backward(r, dxd);
  nf.backward(r.cast<float>(), dxf);
  EXPECT_TRUE(dxf.cast<double>().isApprox(dxd, 1e-4));
  EXPECT_TRUE(nf.linear0().weight_grad().cast<double>().isApprox(nd.linear0().weight_grad(), 1e-4));
}

TEST(Fcn, BuffersAreReusedForTheSameBatch) {
  Rng rng(6);
  Fcn<float> net(5, 4, 2, rng);
  const MatrixF x = random_matrix(3, 5, rng).cast<float>();
  const float* y = net.forward(x).data();
  MatrixF dx(3, 5);
  net.backward(MatrixF::Ones(3, 2), dx);
  EXPECT_EQ(net.forward(x).data(), y);
}

}  // namespace
}  // namespace phri
