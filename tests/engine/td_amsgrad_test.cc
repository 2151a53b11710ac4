#include "phri/td_amsgrad.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace phri {
namespace {

// One tensor of d elements with its gradient, and a one-tensor optimizer over it.
template <typename T>
struct Tensor {
  std::vector<T> value, grad;
  explicit Tensor(std::vector<T> v) : value(std::move(v)), grad(value.size(), T(0)) {}
  std::vector<ParameterRef<T>> refs(const std::string& name = "p") {
    return {{name,
             value.data(),
             grad.data(),
             static_cast<Index>(value.size()),
             {static_cast<int64_t>(value.size())}}};
  }
  void set_grad(const std::vector<double>& g) {
    for (size_t i = 0; i < g.size(); ++i) grad[i] = T(g[i]);
  }
};

OptimizerOptions options(OptimizerOptions::Kind kind, double lr = 0.1) {
  OptimizerOptions o;
  o.kind = kind;
  o.lr = lr;
  return o;
}

const std::vector<std::vector<double>> kGrads = {
    {0.1, -0.2, 0.3, 0.05}, {0.12, -0.1, 0.25, -0.02}, {-0.05, -0.15, 0.4, 0.01}};
const std::vector<double> kStart = {0.5, -1.0, 2.0, 0.0};

// θ, m and W after each of three steps from kStart with kGrads, lr 0.1 and
// docs/model.md#optimizer-td-amsgrad's defaults, computed independently in Python from the formulas
// of docs/model.md#optimizer-td-amsgrad.
struct Expected {
  std::vector<double> theta, m;
  double big_w;
};
const std::vector<Expected> kTdAmsGrad = {
    {{0.49999993762186, -0.9999999376218569, 1.9999999376218558, -6.237813376500923e-08},
     {6.237814624063598e-09, -1.2475629248127196e-08, 1.871344387219079e-08, 3.118907312031799e-09},
     8.100000505263017},
    {{0.4997782071225548, -0.9998708096444705, 1.9998151346317097, 0.00010709830013418032},
     {4.653487785759884e-05, -3.878633950997805e-05, 9.69533779829811e-05, -7.7516560456118e-06},
     7.292828166355768},
    {{0.4997271930157722, -0.9995408186310016, 1.999398780010169, 0.00011951396232949915},
     {1.3089243068788265e-05, -0.00013900402684470303, 0.0003642048726348168,
      -1.0635684934542953e-06},
     6.56793463948431}};
const std::vector<Expected> kAdam = {
    {{0.400000009999999, -0.9000000049999998, 1.9000000033333333, -0.09999998000000399},
     {0.01, -0.02, 0.03, 0.005},
     9.0},
    {{0.2999387076009983, -0.8067820470153658, 1.8008827194642782, -0.1345605557135668},
     {0.021, -0.028, 0.052, 0.0025},
     9.0},
    {{0.24576475112759016, -0.7113485617950414, 1.7016540054487779, -0.17249972219238294},
     {0.0139, -0.0402, 0.0868, 0.00325},
     9.0}};

template <typename T>
void check_three_steps(OptimizerOptions::Kind kind, const std::vector<Expected>& expected,
                       double tol) {
  Tensor<T> t(std::vector<T>(kStart.begin(), kStart.end()));
  TdAmsGrad<T> opt(t.refs(), options(kind));
  for (size_t k = 0; k < 3; ++k) {
    t.set_grad(kGrads[k]);
    opt.step();
    const auto st = opt.state();
    EXPECT_EQ(st[0].k, static_cast<int64_t>(k + 1));
    EXPECT_NEAR(st[0].big_w, expected[k].big_w, tol * expected[k].big_w) << "step " << k + 1;
    for (size_t i = 0; i < 4; ++i) {
      const double th = expected[k].theta[i], m = expected[k].m[i];
      EXPECT_NEAR(t.value[i], th, tol * std::max(1.0, std::abs(th))) << "step " << k + 1;
      EXPECT_NEAR(st[0].m[i], m, tol * std::abs(m)) << "step " << k + 1 << " m " << i;
    }
  }
}

TEST(TdAmsGrad, ThreeStepsMatchHandComputedValues) {
  check_three_steps<double>(OptimizerOptions::Kind::kTdAmsGrad, kTdAmsGrad, 1e-12);
}

TEST(TdAmsGrad, ThreeStepsInFloatMatchToFloatPrecision) {
  // In float 1 − βw of the first step (~1e-9) only survives because it is computed as w/(W+w).
  check_three_steps<float>(OptimizerOptions::Kind::kTdAmsGrad, kTdAmsGrad, 2e-5);
}

TEST(Adam, ThreeStepsMatchHandComputedValues) {
  check_three_steps<double>(OptimizerOptions::Kind::kAdam, kAdam, 1e-12);
  check_three_steps<float>(OptimizerOptions::Kind::kAdam, kAdam, 2e-5);
}

TEST(TdAmsGrad, FirstGradientBarelyMovesTheMomentum) {
  Tensor<double> t({0.0, 0.0, 0.0});
  TdAmsGrad<double> opt(t.refs(), options(OptimizerOptions::Kind::kTdAmsGrad));
  t.set_grad({1.0, -2.0, 0.5});
  opt.step();
  // v = 0, so w = (d+ν)/(ν + Σg²/ε) ≈ 6ε/5.25 and m = w/(W+w)·g.
  const double w = 6.0 / (3.0 + 5.25 / 1e-8);
  EXPECT_NEAR(opt.state()[0].m[0], w / (9.0 + w) * 1.0, 1e-22);
}

TEST(TdAmsGrad, MaximumOfTheSecondMomentDecaysByLambda) {
  OptimizerOptions o = options(OptimizerOptions::Kind::kTdAmsGrad);
  o.decay = 0.9995;  // above β2, so v falls below the decaying maximum
  Tensor<double> t({0.0, 0.0});
  TdAmsGrad<double> opt(t.refs(), o);
  t.set_grad({2.0, -1.0});
  opt.step();
  const double v1 = opt.state()[0].v_max[0];
  EXPECT_DOUBLE_EQ(v1, 0.001 * 4.0);
  t.set_grad({0.0, 0.0});
  for (int k = 1; k <= 50; ++k) {
    opt.step();
    const auto st = opt.state()[0];
    EXPECT_NEAR(st.v_max[0], std::pow(0.9995, k) * v1, 1e-15);
    EXPECT_LT(st.v[0], st.v_max[0]);
  }
  // λ = 1 is AmsGrad: the maximum stays.
  o.decay = 1.0;
  Tensor<double> u({0.0});
  TdAmsGrad<double> ams(u.refs(), o);
  u.set_grad({2.0});
  ams.step();
  u.set_grad({0.0});
  for (int k = 0; k < 10; ++k) ams.step();
  EXPECT_DOUBLE_EQ(ams.state()[0].v_max[0], v1);
}

TEST(TdAmsGrad, OutlierMovesTheMomentumLessThanAdam) {
  const std::vector<double> usual(8, 0.1), outlier(8, 10.0);
  double moved[2];
  for (int a = 0; a < 2; ++a) {
    Tensor<double> t(std::vector<double>(8, 0.0));
    TdAmsGrad<double> opt(t.refs(), options(a == 0 ? OptimizerOptions::Kind::kTdAmsGrad
                                                   : OptimizerOptions::Kind::kAdam));
    t.set_grad(usual);
    for (int k = 0; k < 30; ++k) opt.step();
    const double before = opt.state()[0].m[0];
    t.set_grad(outlier);
    opt.step();
    moved[a] = opt.state()[0].m[0] - before;
  }
  EXPECT_NEAR(moved[1], 0.1 * (10.0 - 0.1 * (1 - std::pow(0.9, 30))), 1e-12);  // Adam
  EXPECT_GT(moved[0], 0.0);
  EXPECT_LT(moved[0], 0.01 * moved[1]);
}

TEST(TdAmsGrad, StateRoundTripsAndResumesExactly) {
  Tensor<float> a({0.3f, -0.7f, 1.1f}), b({0.0f, 0.0f});
  std::vector<ParameterRef<float>> refs = a.refs("x");
  const auto rb = b.refs("y");
  refs.insert(refs.end(), rb.begin(), rb.end());
  TdAmsGrad<float> opt(refs, options(OptimizerOptions::Kind::kTdAmsGrad, 1e-2));
  for (int k = 0; k < 4; ++k) {
    a.set_grad({0.1 * k, -0.3, 0.2});
    b.set_grad({0.5, -0.01 * k});
    opt.step();
  }
  // A second optimizer over copies of the values, restored from the exported state.
  Tensor<float> a2 = a, b2 = b;
  std::vector<ParameterRef<float>> refs2 = a2.refs("x");
  const auto rb2 = b2.refs("y");
  refs2.insert(refs2.end(), rb2.begin(), rb2.end());
  TdAmsGrad<float> resumed(refs2, options(OptimizerOptions::Kind::kTdAmsGrad, 1e-2));
  ASSERT_TRUE(resumed.restore(opt.state()).ok());
  for (int k = 0; k < 3; ++k) {
    a.set_grad({-0.2, 0.1 * k, 0.3});
    b.set_grad({0.05, 0.4});
    a2.grad = a.grad;
    b2.grad = b.grad;
    opt.step();
    resumed.step();
  }
  EXPECT_EQ(a.value, a2.value);
  EXPECT_EQ(b.value, b2.value);
  EXPECT_EQ(opt.state()[1].m, resumed.state()[1].m);
  EXPECT_EQ(opt.state()[1].big_w, resumed.state()[1].big_w);
}

TEST(TdAmsGrad, RestoreRefusesAMismatchedState) {
  Tensor<float> a({1.0f, 2.0f});
  TdAmsGrad<float> opt(a.refs("x"), options(OptimizerOptions::Kind::kTdAmsGrad));
  auto st = opt.state();
  st[0].name = "z";
  EXPECT_EQ(opt.restore(st).code(), Status::Code::kInvalidArgument);
  st = opt.state();
  st[0].v.push_back(0.0f);
  EXPECT_EQ(opt.restore(st).code(), Status::Code::kInvalidArgument);
  st = opt.state();
  st.push_back(st[0]);
  EXPECT_EQ(opt.restore(st).code(), Status::Code::kInvalidArgument);
  EXPECT_TRUE(opt.restore(opt.state()).ok());
}

TEST(TdAmsGrad, ZeroGradClearsEveryGradient) {
  Tensor<float> a({1.0f, 2.0f});
  a.set_grad({3.0, 4.0});
  TdAmsGrad<float> opt(a.refs(), options(OptimizerOptions::Kind::kAdam));
  opt.zero_grad();
  EXPECT_EQ(a.grad, (std::vector<float>{0.0f, 0.0f}));
}

}  // namespace
}  // namespace phri
