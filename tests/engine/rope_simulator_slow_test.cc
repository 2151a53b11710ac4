// Longer runs of the rope simulator (label "slow": left out of the sanitizer run).
#include <gtest/gtest.h>

#include <cmath>

#include "phri/rope_simulator.h"

namespace phri {
namespace {

TEST(RopeSimulatorSlow, HundredsOfRandomTrialsStayBounded) {
  // 400 trials with freshly drawn parameters, 3 s each after settling.
  for (int i = 0; i < 400; ++i) {
    Rng rng(20000 + i);
    const RopeTrial trial = sample_rope_trial(RopeCondition::from_index(i % 8), rng);
    auto r = simulate_rope_trial(trial, 90, rng);
    ASSERT_TRUE(r.ok()) << r.status().message();
    ASSERT_TRUE(r->obs.allFinite() && r->act.allFinite()) << i;
    EXPECT_LT(r->obs.leftCols(57).cwiseAbs().maxCoeff(), 4.0) << i;
    EXPECT_LT(r->obs.rightCols(3).cwiseAbs().maxCoeff(), 3.0) << i;
    EXPECT_LT(r->act.cwiseAbs().maxCoeff(), 10.0) << i;
    EXPECT_LT(r->rope_tension.maxCoeff(), 200.0) << i;
  }
}

TEST(RopeSimulatorSlow, PaperSizedDatasetSummary) {
  // 8 conditions × (11 + 3 + 3) trajectories × 900 steps, as in the paper.
  SimulationOptions o;
  auto sim = simulate_rope(o);
  ASSERT_TRUE(sim.ok()) << sim.status().message();
  ASSERT_EQ(sim->dataset.trajectories.size(), 136u);
  for (const Trajectory& t : sim->dataset.trajectories) {
    ASSERT_EQ(t.obs.rows(), 900);
    ASSERT_TRUE(t.obs.allFinite() && t.act.allFinite());
  }
  const auto rows = summarize_conditions(*sim);
  ASSERT_EQ(rows.size(), 8u);
  for (const ConditionSummary& r : rows) {
    const RopeCondition c = RopeCondition::from_index(static_cast<int>(&r - rows.data()));
    const double period = c.motion == RopeMotion::kSwinging
                              ? 0.6 * M_PI
                              : 1.0 / (c.speed == RopeSpeed::kFast ? 1.2 : 0.8);
    EXPECT_NEAR(r.wrist_period, period, 0.08 * period) << r.condition;
    EXPECT_GT(r.wrist_amplitude, 0.08) << r.condition;
    EXPECT_GT(r.rope_tension, 0.5) << r.condition;
    // Mean |θ̇| of the profile: 5/6 of v for the trapezoid, 2/π of v for the cosine.
    const double v = c.profile().max_velocity();
    const double speed = c.motion == RopeMotion::kRotation ? 5.0 / 6.0 * v : 2.0 / M_PI * v;
    EXPECT_NEAR(r.robot_speed, speed, 0.1 * speed) << r.condition;
  }
}

}  // namespace
}  // namespace phri
