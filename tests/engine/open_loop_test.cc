#include "phri/open_loop.h"

#include <gtest/gtest.h>

#include <cmath>

#include "engine/periodic_dataset.h"
#include "phri/batch.h"
#include "phri/checkpoint.h"
#include "phri/job_data.h"
#include "phri/trainer.h"

namespace phri {
namespace {

ModelShape small_shape() {
  ModelShape shape;
  shape.obs_dim = 4;
  shape.act_dim = 2;
  shape.state_dim = 3;
  shape.n_rc = 25;
  shape.hidden = 7;
  shape.history_dim = 3;
  return shape;
}

struct Series {
  MatrixF obs, act;
};

Series random_series(const ModelShape& shape, int steps, uint64_t seed) {
  Rng rng(seed);
  Series s{MatrixF(steps, shape.obs_dim), MatrixF(steps, shape.act_dim)};
  for (Index i = 0; i < s.obs.size(); ++i) s.obs.data()[i] = static_cast<float>(rng.normal());
  for (Index i = 0; i < s.act.size(); ++i) s.act.data()[i] = static_cast<float>(rng.normal());
  return s;
}

// The open-loop prediction computed module by module from the model's FCNs and reservoirs,
// with reservoir states of its own: the reference for predict_open_loop.
MatrixF hand_run(PhriModel<float>& model, const Series& data, int t0, int horizon,
                 OpenLoopKind kind) {
  const ModelShape& sh = model.shape();
  const int s = sh.state_dim, a = sh.act_dim, o = sh.obs_dim;
  ReservoirState hs, ha;
  hs.reset(1, sh.n_rc);
  ha.reset(1, sh.n_rc);
  MatrixF pred(horizon, o);
  MatrixF state(1, s), fed(1, s);
  for (int t = 0; t < t0 + horizon; ++t) {
    const MatrixF re_s = hs.re.leftCols(1).transpose();
    const MatrixF re_a = ha.re.leftCols(1).transpose();
    const MatrixF feat_s = model.module(kFeatS).forward(re_s);
    const MatrixF feat_a = model.module(kFeatA).forward(re_a);
    if (t <= t0) {
      MatrixF enc_in(1, o + sh.history_dim);
      enc_in << data.obs.row(t), feat_s;
      state = model.module(kEncS).forward(enc_in).leftCols(s);
    } else if (kind == OpenLoopKind::kMemory) {
      state = model.module(kPriorS).forward(feat_s).leftCols(s);
    } else {
      state = fed;
    }
    MatrixF pol_in(1, s + sh.history_dim);
    pol_in << state, feat_a;
    MatrixF action = model.module(kPolicy).forward(pol_in).leftCols(a);
    if (!model.flags().dynamics) action.setOnes();
    MatrixF dyn_in(1, s + a);
    dyn_in << state, action;
    fed = model.module(kDyn).forward(dyn_in);
    const MatrixF out = model.module(kDec).forward(fed);
    if (t >= t0) pred.row(t - t0) = out.leftCols(o);
    model.rc_s().step(state, hs);
    const MatrixF a_t = data.act.row(t);
    model.rc_a().step(a_t, ha);
  }
  return pred;
}

class OpenLoopConditions : public ::testing::TestWithParam<std::string> {};

TEST_P(OpenLoopConditions, PredictionEqualsAHandRunOfTheModules) {
  const Flags flags = *parse_flags(GetParam());
  PhriModel<float> model = job_model<float>(small_shape(), flags, 7);
  const Series data = random_series(small_shape(), 40, 3);
  for (OpenLoopKind kind : {OpenLoopKind::kMemory, OpenLoopKind::kDynamics}) {
    Result<MatrixF> pred = predict_open_loop(model, data.obs, data.act, 12, 9, kind);
    ASSERT_TRUE(pred.ok()) << pred.status().message();
    const MatrixF expected = hand_run(model, data, 12, 9, kind);
    ASSERT_EQ(pred->rows(), 9);
    for (Index k = 0; k < 9; ++k) {
      for (Index c = 0; c < pred->cols(); ++c) {
        EXPECT_NEAR((*pred)(k, c), expected(k, c), 1e-5) << "k " << k + 1 << " column " << c;
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Flags, OpenLoopConditions,
                         ::testing::Values("+D+A+C", "-D-A-C", "+D-A-C", "-D+A+C"));

TEST(OpenLoop, ReadsNoObservationAfterTheStart) {
  PhriModel<float> model = job_model<float>(small_shape(), *parse_flags("+D+A+C"), 11);
  Series data = random_series(small_shape(), 60, 5);
  const int t0 = 20;
  for (OpenLoopKind kind : {OpenLoopKind::kMemory, OpenLoopKind::kDynamics}) {
    const MatrixF before = *predict_open_loop(model, data.obs, data.act, t0, 30, kind);
    Series changed = data;
    changed.obs.bottomRows(changed.obs.rows() - t0 - 1).setConstant(123.0f);
    const MatrixF after = *predict_open_loop(model, changed.obs, changed.act, t0, 30, kind);
    EXPECT_EQ(before, after);
    // An observation up to t0 does change it.
    changed.obs.row(t0).array() += 1.0f;
    EXPECT_NE(before, *predict_open_loop(model, changed.obs, changed.act, t0, 30, kind));
  }
}

TEST(OpenLoop, FirstHorizonIsTheOneStepPredictionAndKindsDifferLater) {
  PhriModel<float> model = job_model<float>(small_shape(), *parse_flags("+D+A+C"), 2);
  const Series data = random_series(small_shape(), 50, 9);
  const MatrixF memory =
      *predict_open_loop(model, data.obs, data.act, 10, 20, OpenLoopKind::kMemory);
  const MatrixF dynamics =
      *predict_open_loop(model, data.obs, data.act, 10, 20, OpenLoopKind::kDynamics);
  EXPECT_EQ(memory.row(0), dynamics.row(0));
  EXPECT_NE(memory.row(5), dynamics.row(5));
  // The closed-loop prediction of step 10.
  model.begin_batch(1);
  for (int t = 0; t <= 10; ++t) {
    const MatrixF o = data.obs.row(t), a = data.act.row(t);
    model.forward(o, a, nullptr);
    model.advance();
  }
  EXPECT_EQ(MatrixF(model.observation_pred()), MatrixF(memory.row(0)));
}

TEST(OpenLoop, RefusesStartsWithoutHorizonSteps) {
  PhriModel<float> model = job_model<float>(small_shape(), *parse_flags("+D+A+C"), 2);
  const Series data = random_series(small_shape(), 40, 9);
  EXPECT_TRUE(predict_open_loop(model, data.obs, data.act, 9, 30, OpenLoopKind::kMemory).ok());
  Result<MatrixF> late =
      predict_open_loop(model, data.obs, data.act, 10, 30, OpenLoopKind::kMemory);
  ASSERT_FALSE(late.ok());
  EXPECT_EQ(late.status().field(), "start");
  EXPECT_FALSE(predict_open_loop(model, data.obs, data.act, -1, 5, OpenLoopKind::kMemory).ok());
}

TEST(OpenLoop, StartsEveryStrideWithAWholeHorizon) {
  const OpenLoopOptions o;  // K = 30, stride 30
  EXPECT_FALSE(is_open_loop_start(0, 900, o));
  EXPECT_TRUE(is_open_loop_start(30, 900, o));
  EXPECT_FALSE(is_open_loop_start(31, 900, o));
  EXPECT_TRUE(is_open_loop_start(869 - 29, 900, o));  // 840
  EXPECT_FALSE(is_open_loop_start(870, 900, o));      // 870 + 30 > 899
  EXPECT_TRUE(is_open_loop_start(30, 61, o));
  EXPECT_FALSE(is_open_loop_start(30, 60, o));
  EXPECT_EQ(at_horizon({1.0, 2.0}, 2), 2.0);
  EXPECT_TRUE(std::isnan(at_horizon({1.0, 2.0}, 3)));
}

// The trainer's pooled open-loop errors equal the mean of predict_open_loop's squared errors
// over every start of every test trajectory, run on the trained model from its checkpoint (to
// float rounding: the trainer runs the two test trajectories as one batch).
TEST(OpenLoop, TrainerPoolsThePredictionsOfEveryStart) {
  const Dataset dataset = testing::periodic_dataset(4, 1, 2, 95, 21);
  TrainConfig config;
  config.epochs = 1;
  config.batch = 4;
  config.n_rc = 20;
  config.hidden = 6;
  config.history_dim = 3;
  const std::string checkpoint = ::testing::TempDir() + "/open_loop_test.safetensors";
  TrainHooks hooks;
  hooks.checkpoint_path = checkpoint;
  Result<TrainOutcome> out = train(dataset, config, *parse_flags("+D+A+C"), 4, hooks);
  ASSERT_TRUE(out.ok()) << out.status().message();
  ASSERT_EQ(out->test.rollout_obs_mse.size(), 30u);
  ASSERT_EQ(out->test.dyn_rollout_obs_mse.size(), 30u);
  ASSERT_EQ(out->epochs[0].val.rollout_obs_mse.size(), 30u);
  Result<CheckpointModel> loaded = model_from_checkpoint(*read_safetensors(checkpoint));
  ASSERT_TRUE(loaded.ok()) << loaded.status().message();
  std::remove(checkpoint.c_str());
  const Normalization& n = dataset.normalization;
  for (OpenLoopKind kind : {OpenLoopKind::kMemory, OpenLoopKind::kDynamics}) {
    std::vector<double> sum(30, 0.0);
    long count = 0;
    for (const Trajectory& t : dataset.trajectories) {
      if (t.split != "test") continue;
      const MatrixF obs = ((t.obs.rowwise() - n.obs_mean.transpose()).array().rowwise() /
                           n.obs_std.transpose().array())
                              .matrix()
                              .cast<float>();
      const MatrixF act = ((t.act.rowwise() - n.act_mean.transpose()).array().rowwise() /
                           n.act_std.transpose().array())
                              .matrix()
                              .cast<float>();
      for (int t0 = 30; t0 + 30 <= obs.rows() - 1; t0 += 30) {
        const MatrixF pred = *predict_open_loop(loaded->model, obs, act, t0, 30, kind);
        for (int k = 1; k <= 30; ++k) {
          sum[k - 1] += (pred.row(k - 1) - obs.row(t0 + k)).cast<double>().squaredNorm();
        }
        count += obs.cols();
      }
    }
    ASSERT_GT(count, 0);
    const std::vector<double>& got =
        kind == OpenLoopKind::kMemory ? out->test.rollout_obs_mse : out->test.dyn_rollout_obs_mse;
    for (int k = 1; k <= 30; ++k) {
      EXPECT_NEAR(got[k - 1], sum[k - 1] / static_cast<double>(count), 1e-6 * got[k - 1])
          << "k " << k;
    }
  }
  // k = 1 of both kinds is the same one-step prediction.
  EXPECT_EQ(out->test.rollout_obs_mse[0], out->test.dyn_rollout_obs_mse[0]);
}

// The closed loop of an evaluation is the same, bit for bit, whether open-loop runs branch off
// it (their feat_a reused for the steps they walked, h^a left at their end) or not, for
// trajectories of different lengths in one batch.
TEST(OpenLoop, ClosedLoopTakesTheRunsActionFeaturesUnchanged) {
  Dataset dataset = testing::periodic_dataset(3, 0, 0, 130, 5);
  dataset.trajectories[1].obs.conservativeResize(75, Eigen::NoChange);
  dataset.trajectories[1].act.conservativeResize(75, Eigen::NoChange);
  Result<JobData> data = stage_dataset(dataset, ::testing::TempDir());
  ASSERT_TRUE(data.ok()) << data.status().message();
  ModelShape shape = small_shape();
  shape.obs_dim = data->obs_dim();
  shape.act_dim = data->act_dim();
  const std::vector<int> rows = {0, 1, 2};
  for (const char* flags : {"+D+A+C", "-D+A-C"}) {
    // Per step: [ô_{t+1} | μ_π | μ_q | ã_t], row after row.
    std::vector<MatrixF> outputs[2];
    int reused = 0;
    for (int pass = 0; pass < 2; ++pass) {
      PhriModel<float> model = job_model<float>(shape, *parse_flags(flags), 7);
      Batch batch;
      batch.assign(*data, rows.data(), 3);
      OpenLoopEvaluator open_loop(*data, OpenLoopOptions{});
      open_loop.begin_batch(rows.data(), 3);
      model.begin_batch(3);
      MatrixF obs(3, shape.obs_dim), obs_next(3, shape.obs_dim), act(3, shape.act_dim);
      for (int t = 0; t < batch.steps(); ++t) {
        ASSERT_TRUE(batch.read_step(t, obs, obs_next, act).ok());
        const bool reuse = pass == 1 && open_loop.has_action_features(t);
        reused += reuse ? 1 : 0;
        if (reuse) {
          model.forward_with_action_features(obs, open_loop.action_features(t));
        } else if (pass == 1) {
          model.forward_means(obs, act);  // as the evaluation
        } else {
          model.forward(obs, act, nullptr);
        }
        MatrixF out(3, shape.obs_dim + 2 * shape.act_dim + shape.state_dim);
        out << model.observation_pred(), model.policy_mean(), model.state_mean(),
            model.action_used();
        outputs[pass].push_back(out);
        if (reuse) {
          model.advance_state();
        } else {
          model.advance();
        }
        if (pass == 1) {
          ASSERT_TRUE(open_loop.after_step(model, batch, t, obs_next).ok());
        }
      }
    }
    // Starts 30, 60 and 90 (the longest row), each reused for the 29 steps after it.
    EXPECT_EQ(reused, 3 * 29) << flags;
    ASSERT_EQ(outputs[0].size(), outputs[1].size());
    for (size_t t = 0; t < outputs[0].size(); ++t) {
      ASSERT_EQ(outputs[0][t], outputs[1][t]) << flags << " step " << t;
    }
  }
}

TEST(ModelFromCheckpoint, RefusesWhatIsNotAPhriCheckpoint) {
  SafetensorsFile empty;
  EXPECT_FALSE(model_from_checkpoint(empty).ok());
  empty.metadata["format"] = "phri-checkpoint/1";
  empty.metadata["config"] = R"({"obs_dim": 4})";
  Result<CheckpointModel> r = model_from_checkpoint(empty);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("act_dim"), std::string::npos);
}

}  // namespace
}  // namespace phri
