#include "phri/phri_model.h"

#include <gtest/gtest.h>

#include <cmath>

#include "phri/normal.h"

namespace phri {
namespace {

constexpr double kBeta1 = 0.3, kBeta2 = 0.2, kBeta3 = 0.7;

ModelShape tiny_shape() {
  ModelShape shape;
  shape.obs_dim = 4;
  shape.act_dim = 2;
  shape.state_dim = 3;
  shape.n_rc = 12;
  shape.hidden = 6;
  shape.history_dim = 3;
  return shape;
}

template <typename T>
PhriModel<T> make_model(const ModelShape& shape, const Flags& flags, uint64_t seed) {
  Rng init(seed), rs(seed + 100), ra(seed + 200);
  return PhriModel<T>(shape, flags, init, rs, ra);
}

template <typename T>
Matrix<T> random_matrix(Index rows, Index cols, Rng& rng) {
  Matrix<T> m(rows, cols);
  for (Index i = 0; i < m.size(); ++i) m.data()[i] = T(rng.normal());
  return m;
}

// One step's inputs.
template <typename T>
struct StepData {
  Matrix<T> obs, obs_next, act;
  StepNoise<T> noise;
  Vector<T> weight;
};

template <typename T>
StepData<T> random_step(const ModelShape& shape, Index batch, Rng& rng) {
  StepData<T> d;
  d.obs = random_matrix<T>(batch, shape.obs_dim, rng);
  d.obs_next = random_matrix<T>(batch, shape.obs_dim, rng);
  d.act = random_matrix<T>(batch, shape.act_dim, rng);
  d.noise.state = random_matrix<T>(batch, shape.state_dim, rng);
  d.noise.action = random_matrix<T>(batch, shape.act_dim, rng);
  d.weight = Vector<T>::Constant(batch, T(1) / T(batch));
  return d;
}

template <typename T>
double step_loss(PhriModel<T>& model, const StepData<T>& d) {
  model.forward(d.obs, d.act, &d.noise);
  return model.loss(d.obs_next, d.act, d.weight, kBeta1, kBeta2, kBeta3);
}

// Central differences of L_t against the analytic gradient, for every parameter tensor.
void check_gradients(const Flags& flags) {
  SCOPED_TRACE(to_string(flags));
  const ModelShape shape = tiny_shape();
  const Index batch = 3;
  PhriModel<double> model = make_model<double>(shape, flags, 11);
  model.begin_batch(batch);
  Rng rng(5);
  // A few steps first, so that the reservoir states (constants here) are not zero.
  for (int t = 0; t < 3; ++t) {
    StepData<double> warm = random_step<double>(shape, batch, rng);
    model.forward(warm.obs, warm.act, &warm.noise);
    model.advance();
  }
  StepData<double> d = random_step<double>(shape, batch, rng);
  d.weight << 0.5, 0.3, 0.2;  // unequal row shares exercise the row weighting

  model.zero_grad();
  step_loss(model, d);
  model.backward();
  std::vector<ParameterRef<double>> params = model.parameters();
  ASSERT_EQ(params.size(), 8u * 10u);
  const double h = 1e-6;
  for (const ParameterRef<double>& p : params) {
    SCOPED_TRACE(p.name);
    double max_grad = 0;
    const Index stride = std::max<Index>(1, p.size / 24);  // up to ~24 entries per tensor
    for (Index i = 0; i < p.size; i += stride) {
      const double saved = p.value[i];
      p.value[i] = saved + h;
      const double up = step_loss(model, d);
      p.value[i] = saved - h;
      const double down = step_loss(model, d);
      p.value[i] = saved;
      const double numeric = (up - down) / (2 * h);
      max_grad = std::max(max_grad, std::abs(p.grad[i]));
      EXPECT_NEAR(p.grad[i], numeric, 1e-6 * std::max(1.0, std::abs(numeric))) << "entry " << i;
    }
    EXPECT_GT(max_grad, 0.0) << "no gradient reaches " << p.name;
  }
}

TEST(PhriModel, FiniteDifferenceGradientsInAllEightConditions) {
  for (const std::string& condition : all_conditions()) {
    Result<Flags> flags = parse_flags(condition);
    ASSERT_TRUE(flags.ok());
    check_gradients(*flags);
  }
}

TEST(PhriModel, ParameterNamesAndShapesFollowPyTorch) {
  const ModelShape shape = tiny_shape();
  PhriModel<float> model = make_model<float>(shape, Flags{}, 1);
  std::vector<ParameterRef<float>> params = model.parameters();
  ASSERT_EQ(params.size(), 80u);
  EXPECT_EQ(params[0].name, "feat_s.0.weight");
  EXPECT_EQ(params[0].shape, (std::vector<int64_t>{6, 12}));
  EXPECT_EQ(params[2].name, "feat_s.1.weight");
  EXPECT_EQ(params[9].name, "feat_s.6.bias");
  EXPECT_EQ(params[9].shape, (std::vector<int64_t>{3}));
  EXPECT_EQ(params[30].name, "enc_s.0.weight");
  EXPECT_EQ(params[30].shape, (std::vector<int64_t>{6, 4 + 3}));
  EXPECT_EQ(params[38].name, "enc_s.6.weight");
  EXPECT_EQ(params[38].shape, (std::vector<int64_t>{6, 6}));
  EXPECT_EQ(params[50].name, "policy.0.weight");
  EXPECT_EQ(params[50].shape, (std::vector<int64_t>{6, 3 + 3}));
  EXPECT_EQ(params[60].name, "dyn.0.weight");
  EXPECT_EQ(params[60].shape, (std::vector<int64_t>{6, 3 + 2}));
  EXPECT_EQ(params[79].name, "dec.6.bias");
  EXPECT_EQ(params[79].shape, (std::vector<int64_t>{12}));
  EXPECT_EQ(model.rc_s().input_dim(), 3);
  EXPECT_EQ(model.rc_a().input_dim(), 2);
  EXPECT_TRUE(model.rc_s().is_complex());
}

TEST(PhriModel, FlagsChangeWhatFeedsDynAndTheLoss) {
  const ModelShape shape = tiny_shape();
  const Index batch = 4;
  Rng rng(3);
  StepData<double> d = random_step<double>(shape, batch, rng);
  Flags with_a, without_a, without_d;
  without_a.auxiliary = false;
  without_d.dynamics = false;
  PhriModel<double> ma = make_model<double>(shape, with_a, 2);
  PhriModel<double> mn = make_model<double>(shape, without_a, 2);
  PhriModel<double> md = make_model<double>(shape, without_d, 2);
  for (PhriModel<double>* m : {&ma, &mn, &md}) m->begin_batch(batch);

  const double loss_a = step_loss(ma, d);
  const double loss_n = step_loss(mn, d);
  // −A drops exactly −β3·ln π(a_t | s_t, h^a) (batch mean); the rest is the same.
  Vector<double> lp(batch);
  normal_log_prob<double>(ma.policy_head(), d.act, lp);
  EXPECT_NEAR(loss_a - loss_n, -kBeta3 * lp.mean(), 1e-12 * std::abs(loss_a));
  EXPECT_NE(loss_a, loss_n);
  // +D feeds ã = μ_π + σ_π ε; −D feeds ones.
  step_loss(md, d);
  EXPECT_TRUE((md.action_used().array() == 1.0).all());
  EXPECT_FALSE((ma.action_used().array() == 1.0).all());
  // Without noise (evaluation) the means feed policy and dyn.
  ma.forward(d.obs, d.act, nullptr);
  EXPECT_EQ(Matrix<double>(ma.state_used()), Matrix<double>(ma.state_mean()));
  EXPECT_EQ(Matrix<double>(ma.action_used()), Matrix<double>(ma.policy_mean()));
  md.forward(d.obs, d.act, nullptr);
  EXPECT_TRUE((md.action_used().array() == 1.0).all());
}

TEST(PhriModel, ReservoirsAdvanceWithTheSampledStateAndTrueAction) {
  const ModelShape shape = tiny_shape();
  const Index batch = 2;
  PhriModel<float> model = make_model<float>(shape, Flags{}, 4);
  model.begin_batch(batch);
  Rng rng(9);
  StepData<float> d = random_step<float>(shape, batch, rng);
  model.forward(d.obs, d.act, &d.noise);
  const MatrixF sample = model.state_used();
  EXPECT_NE(sample, MatrixF(model.state_mean()));
  ReservoirState hs = model.rc_s_state(), ha = model.rc_a_state();
  model.advance();
  model.rc_s().step(sample, hs);
  model.rc_a().step(d.act, ha);
  EXPECT_EQ(hs.h(), model.rc_s_state().h());
  EXPECT_EQ(ha.h(), model.rc_a_state().h());
  EXPECT_GT(hs.h().cwiseAbs().maxCoeff(), 0.0f);
}

TEST(PhriModel, ForwardMeansGivesEvaluationsOutputsWithoutThePriors) {
  const ModelShape shape = tiny_shape();
  const Index batch = 3;
  for (const char* flags : {"+D+A+C", "-D-A-C"}) {
    PhriModel<float> full = make_model<float>(shape, *parse_flags(flags), 6);
    PhriModel<float> means = make_model<float>(shape, *parse_flags(flags), 6);
    full.begin_batch(batch);
    means.begin_batch(batch);
    Rng rng(2);
    for (int t = 0; t < 5; ++t) {
      StepData<float> d = random_step<float>(shape, batch, rng);
      full.forward(d.obs, d.act, nullptr);
      means.forward_means(d.obs, d.act);
      EXPECT_EQ(MatrixF(full.observation_pred()), MatrixF(means.observation_pred())) << flags;
      EXPECT_EQ(MatrixF(full.state_mean()), MatrixF(means.state_mean())) << flags;
      EXPECT_EQ(MatrixF(full.policy_mean()), MatrixF(means.policy_mean())) << flags;
      EXPECT_EQ(MatrixF(full.action_used()), MatrixF(means.action_used())) << flags;
      EXPECT_EQ(full.next_state(), means.next_state()) << flags;
      EXPECT_EQ(MatrixF(full.action_features()), MatrixF(means.action_features())) << flags;
      full.advance();
      means.advance();
      EXPECT_EQ(full.rc_s_state().h(), means.rc_s_state().h()) << flags;
      EXPECT_EQ(full.rc_a_state().h(), means.rc_a_state().h()) << flags;
    }
  }
}

TEST(PhriModel, ParallelStepIsBitIdenticalToSerial) {
  const ModelShape shape = tiny_shape();
  const Index batch = 5;
  PhriModel<float> serial = make_model<float>(shape, Flags{}, 8);
  PhriModel<float> parallel = make_model<float>(shape, Flags{}, 8);
  parallel.set_parallel(true);
  Rng rng(1);
  serial.begin_batch(batch);
  parallel.begin_batch(batch);
  for (int t = 0; t < 4; ++t) {
    StepData<float> d = random_step<float>(shape, batch, rng);
    serial.zero_grad();
    parallel.zero_grad();
    serial.forward(d.obs, d.act, &d.noise);
    parallel.forward(d.obs, d.act, &d.noise);
    const double ls = serial.loss(d.obs_next, d.act, d.weight, kBeta1, kBeta2, kBeta3);
    const double lp = parallel.loss(d.obs_next, d.act, d.weight, kBeta1, kBeta2, kBeta3);
    EXPECT_EQ(ls, lp);
    serial.backward();
    serial.advance();
    parallel.backward_and_advance();
    std::vector<ParameterRef<float>> ps = serial.parameters(), pp = parallel.parameters();
    for (size_t k = 0; k < ps.size(); ++k) {
      for (Index i = 0; i < ps[k].size; ++i) ASSERT_EQ(ps[k].grad[i], pp[k].grad[i]);
    }
    EXPECT_EQ(serial.rc_s_state().h(), parallel.rc_s_state().h());
    EXPECT_EQ(serial.rc_a_state().h(), parallel.rc_a_state().h());
  }
}

}  // namespace
}  // namespace phri
