#include "phri/rope_simulator.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <vector>

namespace phri {
namespace {

double correlation(const VectorD& a, const VectorD& b) {
  const VectorD x = a.array() - a.mean(), y = b.array() - b.mean();
  return x.dot(y) / std::sqrt(x.squaredNorm() * y.squaredNorm());
}

double rms(const VectorD& a) {
  return std::sqrt(a.squaredNorm() / a.size());
}

// Column k's standard deviation.
double column_std(const MatrixD& m, int k) {
  const VectorD c = m.col(k);
  return std::sqrt((c.array() - c.mean()).square().mean());
}

struct Trial {
  RopeTrial trial;
  RopeTrialRecord record;
};

Trial run_trial(int condition, uint64_t seed, int steps) {
  Rng rng(seed);
  Trial t{sample_rope_trial(RopeCondition::from_index(condition), rng), {}};
  auto r = simulate_rope_trial(t.trial, steps, rng);
  EXPECT_TRUE(r.ok()) << r.status().message();
  if (r.ok()) t.record = std::move(*r);
  return t;
}

// --- pieces ---------------------------------------------------------------------------------

TEST(RopeCondition, IndexLabelsAndProfiles) {
  for (int i = 0; i < RopeCondition::kCount; ++i) {
    EXPECT_EQ(RopeCondition::from_index(i).index(), i);
  }
  const RopeCondition c = RopeCondition::from_index(7);
  EXPECT_EQ(c.labels().at("motion"), "swinging");
  EXPECT_EQ(c.labels().at("speed"), "fast");
  EXPECT_EQ(c.labels().at("arm"), "right");
  EXPECT_EQ(c.name(), "swinging/fast/right");
  EXPECT_EQ(RopeCondition::from_index(0).name(), "rotation/slow/left");
  EXPECT_DOUBLE_EQ(RopeCondition::from_index(2).profile().max_velocity(), 1.2);
  EXPECT_DOUBLE_EQ(RopeCondition::from_index(4).profile().max_velocity(), 0.5);
  EXPECT_DOUBLE_EQ(RopeCondition::from_index(6).profile().max_velocity(), 1.0);
}

TEST(RopeChain, HangsAtRestCarryingItsWeight) {
  RopeParams p;
  const Eigen::Vector3d a(1.8, 0, 1.25), b(0.3, 0, 1.15);
  RopeChain rope(p, a, b);
  for (int i = 0; i < 6000; ++i) rope.step(a, b, 1.0 / 1200);
  // Vertical support at both ends = the rope's weight; the velocities have died out.
  const double lift = rope.force_on_robot().z() + rope.force_on_human().z();
  EXPECT_NEAR(-lift, p.mass * 9.81, 0.02 * p.mass * 9.81);
  for (const auto& v : rope.velocities()) EXPECT_LT(v.norm(), 1e-3);
  EXPECT_LT(rope.positions()[p.masses / 2].z(), 1.15);  // it sags
}

TEST(ServoMotor, HoldsItsCommandUnderLoad) {
  ServoParams p;
  ServoMotor m(p, Eigen::Vector3d::Zero());
  MotorCommand hold;
  hold.angle = 0.1;
  for (int i = 0; i < 2400; ++i) m.step(hold, 0.5, 1.0 / 1200);
  EXPECT_NEAR(m.angle(), 0.1, 0.005);  // a stiff servo: millimetres at the tip
  EXPECT_NEAR(m.velocity(), 0.0, 1e-3);
  // It holds gravity and the load: motor torque balances them.
  const double gravity = -p.arm_mass * 9.81 * 0.5 * p.arm_length * std::sin(2 * M_PI * m.angle());
  EXPECT_NEAR(m.torque() + 0.5 + gravity, 0.0, 1e-3);
}

// --- options and determinism ------------------------------------------------------------------

TEST(SimulateRope, ValidatesOptionsNamingTheField) {
  auto check = [](SimulationOptions o, const char* field) {
    auto r = simulate_rope_dataset(o);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), Status::Code::kInvalidArgument);
    EXPECT_EQ(r.status().message().rfind(field, 0), 0u) << r.status().message();
  };
  SimulationOptions o;
  o.train = 0;
  check(o, "train");
  o = {};
  o.val = -1;
  check(o, "val");
  o = {};
  o.test = -2;
  check(o, "test");
  o = {};
  o.steps = 1;
  check(o, "steps");
  o = {};
  o.steps = 100001;
  check(o, "steps");
  o = {};
  o.train = 5000;  // 8 × 5006 × 900 rows: over the limit
  check(o, "steps");
}

TEST(SimulateRope, ShapesLabelsSplitsAndNormalization) {
  SimulationOptions o;
  o.seed = 3;
  o.train = 2;
  o.val = 1;
  o.test = 1;
  o.steps = 12;
  o.name = "tiny-rope";
  auto sim = simulate_rope(o);
  ASSERT_TRUE(sim.ok()) << sim.status().message();
  const Dataset& d = sim->dataset;
  EXPECT_EQ(d.name, "tiny-rope");
  EXPECT_EQ(d.obs_dim, 60);
  EXPECT_EQ(d.act_dim, 3);
  EXPECT_NEAR(d.dt, 1.0 / 30, 1e-15);
  ASSERT_EQ(d.trajectories.size(), 32u);
  EXPECT_EQ(split_indices(d, "train").size(), 16u);
  EXPECT_EQ(split_indices(d, "val").size(), 8u);
  EXPECT_EQ(split_indices(d, "test").size(), 8u);
  EXPECT_EQ(d.trajectories[0].file, "traj_000.csv");
  EXPECT_EQ(d.trajectories[31].file, "traj_031.csv");
  EXPECT_EQ(d.trajectories[2].split, "val");
  EXPECT_EQ(d.trajectories[3].split, "test");
  EXPECT_EQ(d.trajectories[4].split, "train");
  EXPECT_EQ(d.trajectories[4].labels, RopeCondition::from_index(1).labels());
  for (const Trajectory& t : d.trajectories) {
    EXPECT_EQ(t.obs.rows(), 12);
    EXPECT_EQ(t.obs.cols(), 60);
    EXPECT_EQ(t.act.cols(), 3);
    EXPECT_TRUE(t.obs.allFinite() && t.act.allFinite());
  }
  EXPECT_EQ(d.normalization.obs_mean.size(), 60);
  EXPECT_EQ(d.normalization.act_std.size(), 3);
  EXPECT_GT(d.normalization.act_std.minCoeff(), 0.0);
  EXPECT_EQ(sim->stats.size(), 32u);
  const auto summary = summarize_conditions(*sim);
  ASSERT_EQ(summary.size(), 8u);
  EXPECT_EQ(summary[5].condition, "swinging/slow/right");
  EXPECT_EQ(summary[5].trajectories, 4);
}

TEST(SimulateRope, SameSeedSameNumbersWhateverTheThreads) {
  SimulationOptions o;
  o.seed = 11;
  o.train = 1;
  o.val = 0;
  o.test = 1;
  o.steps = 15;
  auto a = simulate_rope_dataset(o);
  Result<Dataset> b = Status::Internal("unset");
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    b = simulate_rope_dataset(o);
  }
  ASSERT_TRUE(a.ok() && b.ok());
  for (size_t i = 0; i < a->trajectories.size(); ++i) {
    EXPECT_EQ(a->trajectories[i].obs, b->trajectories[i].obs);
    EXPECT_EQ(a->trajectories[i].act, b->trajectories[i].act);
  }
  o.seed = 12;
  auto c = simulate_rope_dataset(o);
  ASSERT_TRUE(c.ok());
  EXPECT_NE(a->trajectories[0].obs, c->trajectories[0].obs);
}

TEST(SimulateRope, MoreStepsOrTrajectoriesKeepTheExistingOnes) {
  SimulationOptions o;
  o.seed = 4;
  o.train = 1;
  o.val = 0;
  o.test = 0;
  o.steps = 20;
  auto a = simulate_rope_dataset(o);
  o.train = 2;
  o.test = 1;
  o.steps = 35;
  auto b = simulate_rope_dataset(o);
  ASSERT_TRUE(a.ok() && b.ok());
  for (int c = 0; c < 8; ++c) {
    const Trajectory& ta = a->trajectories[c];      // condition c, train 0
    const Trajectory& tb = b->trajectories[3 * c];  // condition c, train 0
    EXPECT_EQ(ta.labels, tb.labels);
    EXPECT_EQ(ta.obs, tb.obs.topRows(20));
    EXPECT_EQ(ta.act, tb.act.topRows(20));
  }
}

TEST(SimulateRope, WritesAndReadsBackExactly) {
  SimulationOptions o;
  o.train = 1;
  o.val = 1;
  o.test = 0;
  o.steps = 10;
  auto d = simulate_rope_dataset(o);
  ASSERT_TRUE(d.ok());
  const auto dir = std::filesystem::temp_directory_path() /
                   ("phri_rope_roundtrip_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  ASSERT_TRUE(write_dataset(*d, dir.string()).ok());
  auto back = read_dataset(dir.string());
  std::filesystem::remove_all(dir);
  ASSERT_TRUE(back.ok()) << back.status().message();
  ASSERT_EQ(back->trajectories.size(), d->trajectories.size());
  for (size_t i = 0; i < d->trajectories.size(); ++i) {
    EXPECT_EQ(back->trajectories[i].obs, d->trajectories[i].obs);
    EXPECT_EQ(back->trajectories[i].act, d->trajectories[i].act);
    EXPECT_EQ(back->trajectories[i].labels, d->trajectories[i].labels);
  }
  EXPECT_EQ(back->normalization.obs_std, d->normalization.obs_std);
}

// --- stance ---------------------------------------------------------------------------------

TEST(RopeStance, NamesRoundTripAndOthersAreRefused) {
  for (RopeStance s : {RopeStance::kRandom, RopeStance::kArm, RopeStance::kCentered}) {
    auto back = parse_stance(stance_name(s));
    ASSERT_TRUE(back.ok());
    EXPECT_EQ(*back, s);
  }
  EXPECT_STREQ(stance_name(SimulationOptions{}.stance), "random");
  for (const char* bad : {"", "left", "Random", "centred"}) {
    auto r = parse_stance(bad);
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_EQ(r.status().code(), Status::Code::kInvalidArgument);
    EXPECT_EQ(r.status().field(), "stance");
  }
}

// Per trajectory of one arm, the mean lateral (y) position of the body centre (column o55).
struct LateralByArm {
  std::vector<double> left, right;
};

LateralByArm lateral_centre(RopeStance stance) {
  SimulationOptions o;
  o.seed = 21;
  o.train = 4;
  o.val = 0;
  o.test = 0;
  o.steps = 60;
  o.stance = stance;
  auto d = simulate_rope_dataset(o);
  EXPECT_TRUE(d.ok()) << d.status().message();
  LateralByArm out;
  if (!d.ok()) return out;
  for (const Trajectory& t : d->trajectories) {
    const double y = t.obs.col(55).mean();
    (t.labels.at("arm") == "left" ? out.left : out.right).push_back(y);
  }
  return out;
}

double mean_of(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

// The within-arm standard deviation of the per-trajectory means, pooled over both arms.
double pooled_std(const LateralByArm& l) {
  double ss = 0;
  for (const auto* group : {&l.left, &l.right}) {
    const double m = mean_of(*group);
    for (double x : *group) ss += (x - m) * (x - m);
  }
  return std::sqrt(ss / static_cast<double>(l.left.size() + l.right.size() - 2));
}

TEST(RopeStance, RandomStanceDoesNotTellTheArm) {
  const LateralByArm l = lateral_centre(RopeStance::kRandom);
  ASSERT_EQ(l.left.size(), 16u);
  ASSERT_EQ(l.right.size(), 16u);
  const double gap = std::abs(mean_of(l.left) - mean_of(l.right)), spread = pooled_std(l);
  EXPECT_LT(gap, spread);
  // Uniform in ±0.2 m: a standard deviation of 0.2/√3 ≈ 0.115 m.
  EXPECT_GT(spread, 0.08);
  EXPECT_LT(spread, 0.15);
}

TEST(RopeStance, ArmStanceTellsTheArm) {
  const LateralByArm l = lateral_centre(RopeStance::kArm);
  const double gap = std::abs(mean_of(l.left) - mean_of(l.right)), spread = pooled_std(l);
  EXPECT_GT(gap, 3.0 * spread);
  // The body stands to the side opposite the active hand (y is the human's left).
  EXPECT_LT(mean_of(l.left), 0.0);
  EXPECT_GT(mean_of(l.right), 0.0);
}

TEST(RopeStance, CenteredStanceIsNearZero) {
  const LateralByArm l = lateral_centre(RopeStance::kCentered);
  double worst = 0;
  for (const auto* group : {&l.left, &l.right}) {
    for (double y : *group) worst = std::max(worst, std::abs(y));
  }
  // The pelvis at 0: what is left is the body's own motion and the camera noise (a couple of
  // centimetres at most), far below the random stance's spread.
  EXPECT_LT(worst, 0.03);
  EXPECT_LT(pooled_std(l), 0.2 * pooled_std(lateral_centre(RopeStance::kRandom)));
}

TEST(RopeStance, OnlyTheLateralPositionDependsOnTheStance) {
  // The stance draws from its own stream: the trial's other parameters are the same.
  for (int c : {0, 5}) {
    Rng a(31), b(31), z(31);
    const RopeTrial arm = sample_rope_trial(RopeCondition::from_index(c), a, RopeStance::kArm);
    const RopeTrial random =
        sample_rope_trial(RopeCondition::from_index(c), b, RopeStance::kRandom);
    const RopeTrial centered =
        sample_rope_trial(RopeCondition::from_index(c), z, RopeStance::kCentered);
    EXPECT_EQ(a.state().s, b.state().s);
    EXPECT_EQ(a.state().s, z.state().s);
    EXPECT_EQ(arm.body.height, random.body.height);
    EXPECT_EQ(arm.body.stance.x(), random.body.stance.x());
    EXPECT_EQ(arm.hand.reaction_delay, random.hand.reaction_delay);
    EXPECT_EQ(arm.tracker.outlier_rate, centered.tracker.outlier_rate);
    EXPECT_NE(arm.body.stance.y(), random.body.stance.y());
    EXPECT_EQ(centered.body.stance.y(), 0.0);
    EXPECT_LE(std::abs(random.body.stance.y()), 0.2);
  }
}

// --- stability --------------------------------------------------------------------------------

TEST(SimulateRope, StableOverManyRandomTrials) {
  // 40 trials with freshly drawn parameters, 1.5 s each after settling: finite and bounded
  // (rope_simulator_slow_test runs hundreds more and a full-size dataset).
  for (int i = 0; i < 40; ++i) {
    const Trial t = run_trial(i % 8, 5000 + i, 45);
    const RopeTrialRecord& r = t.record;
    ASSERT_EQ(r.obs.rows(), 45) << i;
    ASSERT_TRUE(r.obs.allFinite() && r.act.allFinite()) << i;
    EXPECT_LT(r.obs.leftCols(57).cwiseAbs().maxCoeff(), 4.0) << i;  // positions, m
    EXPECT_LT(r.obs.rightCols(3).cwiseAbs().maxCoeff(), 3.0) << i;  // centre velocity, m/s
    EXPECT_LT(r.act.cwiseAbs().maxCoeff(), 10.0) << i;
    EXPECT_LT(r.rope_tension.maxCoeff(), 200.0) << i;
  }
}

// --- it is the paper's task -------------------------------------------------------------------

class RopeTask : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    trials_ = new std::vector<Trial>();
    for (int c = 0; c < 8; ++c) {
      for (int rep = 0; rep < 2; ++rep) trials_->push_back(run_trial(c, 900 + 10 * c + rep, 450));
    }
  }
  static void TearDownTestSuite() {
    delete trials_;
    trials_ = nullptr;
  }
  // Mean of f over the trials of the conditions that match the filter.
  template <typename F, typename P>
  static double mean_over(P pick, F f) {
    double s = 0;
    int n = 0;
    for (const Trial& t : *trials_) {
      if (!pick(t.trial.condition)) continue;
      s += f(t);
      ++n;
    }
    return s / n;
  }
  static std::vector<Trial>* trials_;
};
std::vector<Trial>* RopeTask::trials_ = nullptr;

TEST_F(RopeTask, TorqueEstimateFollowsTheRope) {
  // Appendix A's τ is the detrended torque the motor exerts. The servo holds the arm against
  // the rope, so τ moves opposite to the rope's torque on the joint (both positive towards +θ):
  // per trial a clearly negative correlation, about −0.6 on average.
  double sum = 0;
  for (const Trial& t : *trials_) {
    const double r = correlation(t.record.external_torque, t.record.rope_torque);
    EXPECT_LT(r, -0.3) << t.trial.condition.name();
    EXPECT_GT(r, -0.95) << t.trial.condition.name();
    sum += r;
  }
  const double mean = sum / static_cast<double>(trials_->size());
  EXPECT_LT(mean, -0.4);
  EXPECT_GT(mean, -0.8);
}

TEST_F(RopeTask, ActionsDependOnTheHuman) {
  // Same seed and trial, a human whose hand stays put: the torque estimate and the actions
  // change by a good part of their size.
  for (int c : {0, 6}) {
    Rng rng(77);
    RopeTrial trial = sample_rope_trial(RopeCondition::from_index(c), rng);
    Rng rng_b = rng;
    auto moving = simulate_rope_trial(trial, 300, rng);
    trial.hand.radius = 0.0;
    trial.hand.noise = 0.0;
    auto still = simulate_rope_trial(trial, 300, rng_b);
    ASSERT_TRUE(moving.ok() && still.ok());
    const VectorD dtau = moving->external_torque - still->external_torque;
    EXPECT_GT(rms(dtau), 0.3 * rms(moving->external_torque)) << c;
    const VectorD dact = moving->act.col(2) - still->act.col(2);
    EXPECT_GT(rms(dact), 0.3 * rms(moving->act.col(2))) << c;
    // The hand changes the rope's tension.
    EXPECT_GT(std::abs(moving->rope_tension.mean() - still->rope_tension.mean()) +
                  rms(moving->rope_tension - still->rope_tension),
              0.2 * moving->rope_tension.mean())
        << c;
  }
}

TEST_F(RopeTask, WristPeriodFollowsTheRobot) {
  for (const Trial& t : *trials_) {
    const RopeCondition& c = t.trial.condition;
    const WristStats w = active_wrist_stats(t.record.obs, c.arm, t.trial.dt);
    const double expected = c.motion == RopeMotion::kSwinging
                                ? 0.6 * M_PI
                                : 1.0 / (c.speed == RopeSpeed::kFast ? 1.2 : 0.8);
    EXPECT_NEAR(w.period, expected, 0.12 * expected) << c.name();
  }
}

TEST_F(RopeTask, SpeedAndAmplitudeFollowTheProfiles) {
  auto is = [](RopeMotion m, RopeSpeed s) {
    return [=](const RopeCondition& c) { return c.motion == m && c.speed == s; };
  };
  auto speed = [](const Trial& t) { return t.record.robot_velocity.cwiseAbs().mean(); };
  auto amplitude = [](const Trial& t) {
    return active_wrist_stats(t.record.obs, t.trial.condition.arm, t.trial.dt).amplitude;
  };
  using M = RopeMotion;
  using S = RopeSpeed;
  EXPECT_GT(mean_over(is(M::kRotation, S::kFast), speed),
            1.3 * mean_over(is(M::kRotation, S::kSlow), speed));
  EXPECT_GT(mean_over(is(M::kSwinging, S::kFast), speed),
            1.5 * mean_over(is(M::kSwinging, S::kSlow), speed));
  // Swinging: a faster profile is a wider swing at the same period.
  EXPECT_GT(mean_over(is(M::kSwinging, S::kFast), amplitude),
            1.1 * mean_over(is(M::kSwinging, S::kSlow), amplitude));
}

TEST_F(RopeTask, RotationCirculatesSwingingGoesBackAndForth) {
  // Signed area rate of the active wrist in the y-z plane over t ∈ [1, 5] s, while the
  // rotation profile holds one direction, relative to a full circle of that radius and
  // period: ≈ 1 for rotation, ≈ 0 for swinging.
  for (const Trial& t : *trials_) {
    const RopeCondition& c = t.trial.condition;
    const int k = body18::wrist(c.arm);
    const MatrixD& o = t.record.obs;
    const double dt = t.trial.dt;
    double y0 = o.block(30, 3 * k + 1, 120, 1).mean(), z0 = o.block(30, 3 * k + 2, 120, 1).mean();
    double area = 0;
    for (int n = 30; n < 150; ++n) {
      const double y = o(n, 3 * k + 1) - y0, z = o(n, 3 * k + 2) - z0;
      const double dy = o(n + 1, 3 * k + 1) - o(n, 3 * k + 1),
                   dz = o(n + 1, 3 * k + 2) - o(n, 3 * k + 2);
      area += 0.5 * (y * dz - z * dy);
    }
    const WristStats w = active_wrist_stats(o, c.arm, dt);
    const double circles = std::abs(area) / (M_PI * w.amplitude * w.amplitude) / (4.0 / w.period);
    if (c.motion == RopeMotion::kRotation) {
      EXPECT_GT(circles, 0.5) << c.name();
    } else {
      EXPECT_LT(circles, 0.25) << c.name();
    }
  }
}

TEST_F(RopeTask, ActiveSideMovesMore) {
  for (const Trial& t : *trials_) {
    const Arm active = t.trial.condition.arm;
    const Arm passive = active == Arm::kLeft ? Arm::kRight : Arm::kLeft;
    auto motion = [&](Arm arm) {
      const int k = body18::wrist(arm);
      return std::hypot(column_std(t.record.obs, 3 * k + 1), column_std(t.record.obs, 3 * k + 2));
    };
    EXPECT_GT(motion(active), 2.0 * motion(passive)) << t.trial.condition.name();
    // The elbow on the active side moves more too.
    auto elbow = [&](Arm arm) {
      const int e = arm == Arm::kLeft ? body18::kLElbow : body18::kRElbow;
      return std::hypot(column_std(t.record.obs, 3 * e + 1), column_std(t.record.obs, 3 * e + 2));
    };
    EXPECT_GT(elbow(active), elbow(passive)) << t.trial.condition.name();
  }
}

}  // namespace
}  // namespace phri
