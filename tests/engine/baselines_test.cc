#include "phri/baselines.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/SVD>
#include <cmath>
#include <string>
#include <vector>

#include "phri/rng.h"
#include "scratch_dir.h"

namespace phri {
namespace {

// A trajectory with the given values (T × obs_dim, T × act_dim).
Trajectory trajectory(const std::string& split, MatrixD obs, MatrixD act) {
  static int count = 0;
  Trajectory t;
  t.file = "t" + std::to_string(count++) + ".csv";
  t.split = split;
  t.labels = {{"motion", "rotation"}, {"arm", "left"}, {"speed", "slow"}};
  t.obs = std::move(obs);
  t.act = std::move(act);
  return t;
}

MatrixD random_matrix(Rng& rng, Index rows, Index cols, double scale = 1.0) {
  MatrixD m(rows, cols);
  for (Index r = 0; r < rows; ++r) {
    for (Index c = 0; c < cols; ++c) m(r, c) = scale * rng.normal();
  }
  return m;
}

Normalization normalization(int obs_dim, int act_dim, double obs_mean, double obs_std,
                            double act_mean, double act_std) {
  return {VectorD::Constant(obs_dim, obs_mean), VectorD::Constant(obs_dim, obs_std),
          VectorD::Constant(act_dim, act_mean), VectorD::Constant(act_dim, act_std)};
}

Dataset dataset(int obs_dim, int act_dim, std::vector<Trajectory> trajectories,
                Normalization n = {}) {
  Dataset d;
  d.name = "handmade";
  d.obs_dim = obs_dim;
  d.act_dim = act_dim;
  d.trajectories = std::move(trajectories);
  d.normalization = std::move(n);
  return d;
}

// Random observations and actions: 3 train, 2 val, 2 test trajectories of 75 steps.
Dataset random_dataset(uint64_t seed) {
  Rng rng(seed);
  std::vector<Trajectory> ts;
  for (const char* split : {"train", "train", "train", "val", "val", "test", "test"}) {
    ts.push_back(trajectory(split, random_matrix(rng, 75, 3), random_matrix(rng, 75, 2)));
  }
  return dataset(3, 2, std::move(ts), normalization(3, 2, 0.25, 1.5, -0.5, 2.0));
}

// --- A direct computation, one value at a time, from the whole training split stacked.

struct Normalized {
  MatrixD obs, act;
};

Normalized normalized(const Trajectory& t, const Normalization& n) {
  Normalized out{t.obs, t.act};
  for (Index r = 0; r < t.obs.rows(); ++r) {
    for (Index c = 0; c < t.obs.cols(); ++c) {
      out.obs(r, c) = (t.obs(r, c) - n.obs_mean[c]) / n.obs_std[c];
    }
    for (Index c = 0; c < t.act.cols(); ++c) {
      out.act(r, c) = (t.act(r, c) - n.act_mean[c]) / n.act_std[c];
    }
  }
  return out;
}

// [o_t, o_{t−1}, a_t or a_{t−1}, 1] of step t.
Eigen::VectorXd input(const Normalized& s, Index t, bool previous_action) {
  const Index n = s.obs.cols(), m = s.act.cols();
  Eigen::VectorXd x(2 * n + m + 1);
  for (Index c = 0; c < n; ++c) {
    x[c] = s.obs(t, c);
    x[n + c] = s.obs(t == 0 ? 0 : t - 1, c);
  }
  for (Index c = 0; c < m; ++c) {
    x[2 * n + c] = previous_action ? (t == 0 ? 0.0 : s.act(t - 1, c)) : s.act(t, c);
  }
  x[2 * n + m] = 1;
  return x;
}

// W [outputs, inputs] with y ≈ W·x, from every training step stacked.
Eigen::MatrixXd reference_fit(const Dataset& d, bool actions) {
  std::vector<Eigen::VectorXd> xs, ys;
  for (const Trajectory& t : d.trajectories) {
    if (t.split != "train") continue;
    const Normalized s = normalized(t, d.normalization);
    for (Index step = 0; step + 1 < s.obs.rows(); ++step) {
      xs.push_back(input(s, step, actions));
      ys.push_back(actions ? Eigen::VectorXd(s.act.row(step).transpose())
                           : Eigen::VectorXd(s.obs.row(step + 1).transpose()));
    }
  }
  Eigen::MatrixXd x(xs.size(), xs[0].size()), y(ys.size(), ys[0].size());
  for (size_t i = 0; i < xs.size(); ++i) {
    x.row(i) = xs[i].transpose();
    y.row(i) = ys[i].transpose();
  }
  Eigen::MatrixXd gram = x.transpose() * x;
  const double ridge = 1e-6 * gram.trace() / static_cast<double>(gram.rows());
  gram.diagonal().array() += ridge;
  return gram.ldlt().solve(x.transpose() * y).transpose();
}

// The training observations' mean and top k right singular vectors (columns).
std::pair<Eigen::VectorXd, Eigen::MatrixXd> reference_pca(const Dataset& d, int k) {
  std::vector<Eigen::VectorXd> rows;
  for (const Trajectory& t : d.trajectories) {
    if (t.split != "train") continue;
    const Normalized s = normalized(t, d.normalization);
    for (Index r = 0; r < s.obs.rows(); ++r) rows.push_back(s.obs.row(r).transpose());
  }
  Eigen::MatrixXd x(rows.size(), d.obs_dim);
  for (size_t i = 0; i < rows.size(); ++i) x.row(i) = rows[i].transpose();
  const Eigen::VectorXd mean = x.colwise().mean().transpose();
  x.rowwise() -= mean.transpose();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(x, Eigen::ComputeThinV);
  return {mean, svd.matrixV().leftCols(k)};
}

struct Mean {
  double sum = 0, count = 0;
  void add(double v) {
    sum += v;
    count += 1;
  }
  double value() const { return sum / count; }
};

// The scores of one split, computed value by value.
SplitBaselines reference_split(const Dataset& d, const std::string& split, int k, int horizon,
                               int stride) {
  const Eigen::MatrixXd w_obs = reference_fit(d, false), w_act = reference_fit(d, true);
  const auto [mean, basis] = reference_pca(d, k);
  Mean persistence, linear, rank, zero, ones, act_linear;
  std::vector<Mean> open_persistence(horizon), open_linear(horizon);
  for (const Trajectory& t : d.trajectories) {
    if (t.split != split) continue;
    const Normalized s = normalized(t, d.normalization);
    const Index steps = s.obs.rows();
    for (Index step = 0; step + 1 < steps; ++step) {
      const Eigen::VectorXd target = s.obs.row(step + 1).transpose();
      const Eigen::VectorXd predicted = w_obs * input(s, step, false);
      const Eigen::VectorXd centred = target - mean;
      const Eigen::VectorXd coordinates = basis.transpose() * centred;
      const Eigen::VectorXd code = basis * coordinates;
      for (Index c = 0; c < d.obs_dim; ++c) {
        persistence.add(std::pow(target[c] - s.obs(step, c), 2));
        linear.add(std::pow(target[c] - predicted[c], 2));
        rank.add(std::pow(centred[c] - code[c], 2));
      }
      const Eigen::VectorXd action = w_act * input(s, step, true);
      for (Index c = 0; c < d.act_dim; ++c) {
        zero.add(std::pow(s.act(step, c), 2));
        ones.add(std::pow(s.act(step, c) - 1, 2));
        act_linear.add(std::pow(s.act(step, c) - action[c], 2));
      }
    }
    for (Index t0 = stride; t0 + horizon <= steps - 1; t0 += stride) {
      Normalized rolled = s;  // observations after t0 replaced by the predictions
      for (int j = 1; j <= horizon; ++j) {
        const Index step = t0 + j;
        const Eigen::VectorXd predicted = w_obs * input(rolled, step - 1, false);
        for (Index c = 0; c < d.obs_dim; ++c) {
          open_persistence[j - 1].add(std::pow(s.obs(step, c) - s.obs(t0, c), 2));
          open_linear[j - 1].add(std::pow(s.obs(step, c) - predicted[c], 2));
          rolled.obs(step, c) = predicted[c];
        }
      }
    }
  }
  SplitBaselines b;
  b.obs = {persistence.value(), linear.value(), rank.value()};
  b.action = {zero.value(), ones.value(), act_linear.value()};
  for (int j = 0; j < horizon; ++j) {
    b.open_loop.persistence.push_back(open_persistence[j].value());
    b.open_loop.linear.push_back(open_linear[j].value());
  }
  return b;
}

void expect_near_split(const SplitBaselines& got, const SplitBaselines& want, double tol) {
  EXPECT_NEAR(got.obs.persistence, want.obs.persistence, tol);
  EXPECT_NEAR(got.obs.linear, want.obs.linear, tol);
  EXPECT_NEAR(got.obs.rank_k, want.obs.rank_k, tol);
  EXPECT_NEAR(got.action.zero, want.action.zero, tol);
  EXPECT_NEAR(got.action.ones, want.action.ones, tol);
  EXPECT_NEAR(got.action.linear, want.action.linear, tol);
  ASSERT_EQ(got.open_loop.persistence.size(), want.open_loop.persistence.size());
  ASSERT_EQ(got.open_loop.linear.size(), want.open_loop.linear.size());
  for (size_t k = 0; k < want.open_loop.linear.size(); ++k) {
    EXPECT_NEAR(got.open_loop.persistence[k], want.open_loop.persistence[k], tol) << k;
    EXPECT_NEAR(got.open_loop.linear[k], want.open_loop.linear[k], tol) << k;
  }
}

TEST(Baselines, EachBaselineMatchesADirectComputation) {
  const Dataset d = random_dataset(7);
  BaselineOptions o;
  o.state_dim = 2;
  o.horizon = 10;
  o.stride = 20;
  Result<Baselines> b = compute_baselines(d, o);
  ASSERT_TRUE(b.ok()) << b.status().message();
  EXPECT_EQ(b->state_dim, 2);
  EXPECT_EQ(b->horizon, 10);
  EXPECT_EQ(b->stride, 20);
  expect_near_split(b->val, reference_split(d, "val", 2, 10, 20), 1e-10);
  expect_near_split(b->test, reference_split(d, "test", 2, 10, 20), 1e-10);
  // Independent steps: the linear fit finds about the mean (half of persistence's error) and
  // two components of three leave about a third of the variance.
  EXPECT_LT(b->val.obs.linear, 0.6 * b->val.obs.persistence);
  EXPECT_GT(b->val.obs.linear, 0.4 * b->val.obs.persistence);
  EXPECT_GT(b->val.obs.rank_k, 0.05);
}

TEST(Baselines, PersistenceZeroAndOnesByHand) {
  // One observation and one action dimension, identity normalization: values as written.
  MatrixD obs(4, 1), act(4, 1);
  obs << 0, 1, 3, 100;
  act << 1, 2, 3, 100;
  MatrixD train_obs(3, 1), train_act(3, 1);
  train_obs << 0, 1, 2;
  train_act << 0, 0.5, 1;
  const Dataset d = dataset(1, 1,
                            {trajectory("train", train_obs, train_act), trajectory("val", obs, act),
                             trajectory("test", obs * 2, act * 2)},
                            normalization(1, 1, 0, 1, 0, 1));
  Result<Baselines> b = compute_baselines(d);
  ASSERT_TRUE(b.ok()) << b.status().message();
  // Targets o_1 … o_3 against o_0 … o_2; actions a_0 … a_2 (the last step is no target).
  EXPECT_DOUBLE_EQ(b->val.obs.persistence, (1.0 + 4.0 + 97.0 * 97.0) / 3);
  EXPECT_DOUBLE_EQ(b->val.action.zero, (1.0 + 4.0 + 9.0) / 3);
  EXPECT_DOUBLE_EQ(b->val.action.ones, (0.0 + 1.0 + 4.0) / 3);
  EXPECT_DOUBLE_EQ(b->test.obs.persistence, 4 * (1.0 + 4.0 + 97.0 * 97.0) / 3);
  EXPECT_DOUBLE_EQ(b->test.action.zero, 4 * (1.0 + 4.0 + 9.0) / 3);
  EXPECT_DOUBLE_EQ(b->test.action.ones, (1.0 + 9.0 + 25.0) / 3);
  // Too short for an open-loop start: nothing to score.
  EXPECT_TRUE(std::isnan(b->val.open_loop.persistence[0]));
}

TEST(Baselines, NormalizationIsApplied) {
  // Observations o_t = 3 t, std 1.5: every normalized step moves by 2, persistence scores 4.
  MatrixD obs(70, 2), act = MatrixD::Constant(70, 1, 7.0);
  for (Index t = 0; t < 70; ++t) obs.row(t).setConstant(3.0 * static_cast<double>(t));
  const Dataset d = dataset(2, 1, {trajectory("train", obs, act), trajectory("val", obs, act)},
                            normalization(2, 1, 10, 1.5, 5, 2));
  Result<Baselines> b = compute_baselines(d);
  ASSERT_TRUE(b.ok()) << b.status().message();
  EXPECT_DOUBLE_EQ(b->val.obs.persistence, 4.0);
  EXPECT_DOUBLE_EQ(b->val.action.zero, 1.0);  // (7 − 5) / 2 = 1
  EXPECT_DOUBLE_EQ(b->val.action.ones, 0.0);
  for (int k = 1; k <= 10; ++k) {
    EXPECT_NEAR(b->val.open_loop.persistence[k - 1], 4.0 * k * k, 1e-9) << k;
  }
}

TEST(Baselines, RankKIsZeroOnObservationsOfRankK) {
  // o = c + L·z with 2 latent factors in 6 dimensions.
  Rng rng(3);
  const MatrixD loadings = random_matrix(rng, 2, 6);
  RowVector<double> centre = random_matrix(rng, 1, 6).row(0);
  std::vector<Trajectory> ts;
  for (const char* split : {"train", "train", "val", "test"}) {
    MatrixD obs = random_matrix(rng, 60, 2) * loadings;
    obs.rowwise() += centre;
    ts.push_back(trajectory(split, obs, random_matrix(rng, 60, 1)));
  }
  const Dataset d = dataset(6, 1, std::move(ts));  // normalization computed from train
  BaselineOptions o;
  o.state_dim = 2;
  Result<Baselines> b = compute_baselines(d, o);
  ASSERT_TRUE(b.ok()) << b.status().message();
  EXPECT_LT(b->val.obs.rank_k, 1e-9);
  EXPECT_LT(b->test.obs.rank_k, 1e-9);
  o.state_dim = 1;  // one factor short
  b = compute_baselines(d, o);
  ASSERT_TRUE(b.ok());
  EXPECT_GT(b->val.obs.rank_k, 1e-2);
  o.state_dim = 32;  // beyond obs_dim: every dimension kept
  b = compute_baselines(d, o);
  ASSERT_TRUE(b.ok());
  EXPECT_LT(b->val.obs.rank_k, 1e-20);
}

TEST(Baselines, LinearRecoversAnExactlyLinearSystem) {
  // o_{t+1} = A o_t + B o_{t−1} + C a_t + d (o_{−1} = o_0) under random actions; and actions
  // a_t = E o_t + F o_{t−1} + G a_{t−1} + h (a_{−1} = 0) under random observations. The
  // normalization has act_mean 0, so that a_{−1} = 0 is the same in raw and normalized units.
  Rng rng(11);
  const MatrixD a = random_matrix(rng, 3, 3, 0.3), b = random_matrix(rng, 3, 3, 0.2),
                c = random_matrix(rng, 2, 3), e = random_matrix(rng, 3, 2),
                f = random_matrix(rng, 3, 2), g = random_matrix(rng, 2, 2, 0.3);
  const RowVector<double> shift = random_matrix(rng, 1, 3).row(0),
                          bias = random_matrix(rng, 1, 2).row(0);
  const auto system = [&](const char* split, bool linear_obs) {
    MatrixD obs = random_matrix(rng, 120, 3), act = random_matrix(rng, 120, 2);
    for (Index t = 0; t < 120; ++t) {
      const Index prev = t == 0 ? 0 : t - 1;
      if (linear_obs && t + 1 < 120) {
        obs.row(t + 1) = obs.row(t) * a + obs.row(prev) * b + act.row(t) * c + shift;
      }
      if (!linear_obs) {
        const RowVector<double> last =
            t == 0 ? RowVector<double>::Zero(2) : RowVector<double>(act.row(t - 1));
        act.row(t) = obs.row(t) * e + obs.row(prev) * f + last * g + bias;
      }
    }
    return trajectory(split, obs, act);
  };
  for (bool linear_obs : {true, false}) {
    std::vector<Trajectory> ts;
    for (const char* split : {"train", "train", "train", "val", "test"}) {
      ts.push_back(system(split, linear_obs));
    }
    const Dataset d = dataset(3, 2, std::move(ts), normalization(3, 2, 0.5, 2.0, 0.0, 3.0));
    Result<Baselines> r = compute_baselines(d);
    ASSERT_TRUE(r.ok()) << r.status().message();
    for (const SplitBaselines* s : {&r->val, &r->test}) {
      if (linear_obs) {
        EXPECT_LT(s->obs.linear, 1e-9 * s->obs.persistence);
        for (double v : s->open_loop.linear) EXPECT_LT(v, 1e-9 * s->obs.persistence);
      } else {
        EXPECT_LT(s->action.linear, 1e-9 * s->action.zero);
      }
    }
  }
}

TEST(Baselines, OpenLoopLinearAtOneStepIsTheOneStepErrorAtTheStarts) {
  // Trajectories of 61 steps with stride 30 and horizon 30 have one start, t0 = 30: the open
  // loop's k = 1 is the linear prediction of o_31 from the true o_30, o_29 and a_30.
  const Dataset d = random_dataset(5);
  Dataset short_steps = d;
  for (Trajectory& t : short_steps.trajectories) {
    t.obs = MatrixD(t.obs.topRows(61));
    t.act = MatrixD(t.act.topRows(61));
  }
  Result<Baselines> b = compute_baselines(short_steps);
  ASSERT_TRUE(b.ok()) << b.status().message();
  const Eigen::MatrixXd w = reference_fit(short_steps, false);
  Mean at_start;
  for (const Trajectory& t : short_steps.trajectories) {
    if (t.split != "val") continue;
    const Normalized s = normalized(t, short_steps.normalization);
    const Eigen::VectorXd predicted = w * input(s, 30, false);
    for (Index c = 0; c < 3; ++c) at_start.add(std::pow(s.obs(31, c) - predicted[c], 2));
  }
  EXPECT_NEAR(b->val.open_loop.linear[0], at_start.value(), 1e-12);
  EXPECT_EQ(b->val.open_loop.linear.size(), 30u);
}

TEST(Baselines, FolderGivesTheSameNumbersAsMemory) {
  const Dataset d = random_dataset(9);
  testing::ScratchDir dir("baselines");
  ASSERT_TRUE(write_dataset(d, dir.str()).ok());
  BaselineOptions o;
  o.horizon = 5;
  o.stride = 10;
  Result<Baselines> memory = compute_baselines(d, o);
  Result<Baselines> folder = compute_baselines_folder(dir.str(), o);
  ASSERT_TRUE(memory.ok()) << memory.status().message();
  ASSERT_TRUE(folder.ok()) << folder.status().message();
  EXPECT_EQ(to_json(*memory), to_json(*folder));
}

TEST(Baselines, JsonShapeWithNullForAnEmptySplit) {
  Dataset d = random_dataset(2);
  for (Trajectory& t : d.trajectories) {
    if (t.split == "test") t.split = "val";
  }
  Result<Baselines> b = compute_baselines(d);
  ASSERT_TRUE(b.ok()) << b.status().message();
  const nlohmann::json j = to_json(*b);
  EXPECT_EQ(j["state_dim"], 3);
  EXPECT_EQ(j["horizon"], 30);
  EXPECT_EQ(j["stride"], 30);
  for (const char* split : {"val", "test"}) {
    const nlohmann::json& s = j[split];
    ASSERT_EQ(s.size(), 3u) << s.dump();
    EXPECT_EQ(s["obs_mse"].size(), 3u);
    EXPECT_EQ(s["action_mse"].size(), 3u);
    EXPECT_EQ(s["open_loop_obs_mse"]["persistence"].size(), 30u);
    EXPECT_EQ(s["open_loop_obs_mse"]["linear"].size(), 30u);
  }
  EXPECT_TRUE(j["val"]["obs_mse"]["rank_k"].is_number());
  EXPECT_TRUE(j["val"]["open_loop_obs_mse"]["linear"][29].is_number());
  EXPECT_TRUE(j["test"]["obs_mse"]["linear"].is_null());
  EXPECT_TRUE(j["test"]["action_mse"]["ones"].is_null());
  EXPECT_TRUE(j["test"]["open_loop_obs_mse"]["persistence"][0].is_null());
}

TEST(Baselines, RefusesBadOptionsAndData) {
  const Dataset d = random_dataset(1);
  BaselineOptions o;
  o.state_dim = 0;
  Result<Baselines> b = compute_baselines(d, o);
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.status().code(), Status::Code::kInvalidArgument);
  EXPECT_EQ(b.status().field(), "state_dim");
  o = {};
  o.stride = 0;
  b = compute_baselines_folder("/nonexistent", o);
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.status().field(), "stride");
  EXPECT_FALSE(compute_baselines_folder("/nonexistent").ok());

  Dataset bad = d;
  bad.trajectories[4].obs = MatrixD::Zero(75, 2);
  EXPECT_EQ(compute_baselines(bad).status().code(), Status::Code::kInvalidArgument);
  bad = d;
  bad.normalization.obs_std[1] = 0;
  EXPECT_EQ(compute_baselines(bad).status().code(), Status::Code::kInvalidArgument);
  bad = d;
  for (Trajectory& t : bad.trajectories) {
    if (t.split != "train") continue;
    t.obs = MatrixD(t.obs.topRows(1));
    t.act = MatrixD(t.act.topRows(1));
  }
  EXPECT_EQ(compute_baselines(bad).status().code(), Status::Code::kFailedPrecondition);
}

}  // namespace
}  // namespace phri
