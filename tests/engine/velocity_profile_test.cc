#include "phri/velocity_profile.h"

#include <gtest/gtest.h>

#include <cmath>

namespace phri {
namespace {

TEST(VelocityProfile, TrapezoidAtEveryBreakpoint) {
  // Table param_motion: t_a = 1, t_c = 4; slow rotation v = 0.8 turns/s.
  const VelocityProfile p = VelocityProfile::Trapezoid(0.8);
  EXPECT_DOUBLE_EQ(p.period(), 12.0);
  const struct {
    double t, v;
  } cases[] = {
      {0.0, 0.0},  {0.5, 0.4},  {1.0, 0.8},  {3.0, 0.8},  {5.0, 0.8},   {5.5, 0.4},
      {6.0, 0.0},  {6.5, -0.4}, {7.0, -0.8}, {9.0, -0.8}, {11.0, -0.8}, {11.5, -0.4},
      {12.0, 0.0}, {12.5, 0.4}, {13.0, 0.8}, {18.0, 0.0}, {23.0, -0.8}, {24.0, 0.0},
  };
  for (const auto& c : cases) EXPECT_NEAR(p.velocity(c.t), c.v, 1e-12) << "t = " << c.t;
}

TEST(VelocityProfile, TrapezoidFastAndCustomTimes) {
  const VelocityProfile p = VelocityProfile::Trapezoid(1.2, 0.5, 2.0);
  EXPECT_DOUBLE_EQ(p.period(), 6.0);
  EXPECT_NEAR(p.velocity(0.25), 0.6, 1e-12);
  EXPECT_NEAR(p.velocity(2.5), 1.2, 1e-12);   // end of the hold, t_a + t_c
  EXPECT_NEAR(p.velocity(3.0), 0.0, 1e-12);   // zero crossing, 2·t_a + t_c
  EXPECT_NEAR(p.velocity(3.5), -1.2, 1e-12);  // 3·t_a + t_c
  EXPECT_NEAR(p.velocity(5.5), -1.2, 1e-12);  // 3·t_a + 2·t_c
  EXPECT_NEAR(p.velocity(5.75), -0.6, 1e-12);
}

TEST(VelocityProfile, Cosine) {
  const double ts = 0.6 * M_PI;
  const VelocityProfile p = VelocityProfile::Cosine(0.5);
  EXPECT_DOUBLE_EQ(p.period(), ts);
  EXPECT_NEAR(p.velocity(0.0), 0.5, 1e-12);
  EXPECT_NEAR(p.velocity(ts / 4), 0.0, 1e-12);
  EXPECT_NEAR(p.velocity(ts / 2), -0.5, 1e-12);
  EXPECT_NEAR(p.velocity(ts / 3), 0.5 * std::cos(2 * M_PI / 3), 1e-12);
  EXPECT_NEAR(p.velocity(ts), 0.5, 1e-12);
  EXPECT_NEAR(VelocityProfile::Cosine(1.0).velocity(ts / 8), std::cos(M_PI / 4), 1e-12);
}

TEST(ReferenceGenerator, EulerIntegration) {
  ReferenceGenerator g(VelocityProfile::Trapezoid(0.8), 0.1);
  auto s0 = g.next();  // t = 0
  EXPECT_DOUBLE_EQ(s0.velocity, 0.0);
  EXPECT_DOUBLE_EQ(s0.angle, 0.0);
  auto s1 = g.next();  // t = 0.1: θ̇ = 0.08, θ = 0.008
  EXPECT_NEAR(s1.velocity, 0.08, 1e-12);
  EXPECT_NEAR(s1.angle, 0.008, 1e-12);
  auto s2 = g.next();  // t = 0.2: θ̇ = 0.16, θ = 0.024
  EXPECT_NEAR(s2.angle, 0.024, 1e-12);
}

TEST(ReferenceGenerator, RotationTurnsAndReturns) {
  // 5·v turns forward by the half period, back to 0 after a full one (motor counts turns).
  const double dt = 1.0 / 30.0;
  ReferenceGenerator g(VelocityProfile::Trapezoid(0.8), dt);
  double peak = 0, angle = 0;
  for (int n = 0; n < 360; ++n) {
    angle = g.next().angle;
    peak = std::max(peak, angle);
  }
  EXPECT_NEAR(peak, 4.0, 0.03);
  EXPECT_NEAR(angle, 0.0, 1e-9);
}

TEST(ReferenceGenerator, SwingAmplitude) {
  // ∫ v cos(2πt/t_s) = v·t_s/(2π)·sin(...): ±0.15 turns at v = 0.5.
  const double dt = 1.0 / 30.0;
  ReferenceGenerator g(VelocityProfile::Cosine(0.5), dt);
  double lo = 0, hi = 0;
  for (int n = 0; n < 900; ++n) {
    const double a = g.next().angle;
    lo = std::min(lo, a);
    hi = std::max(hi, a);
  }
  EXPECT_NEAR(hi, 0.15, 0.01);
  EXPECT_NEAR(lo, -0.15 + 0.0, 0.02);
}

}  // namespace
}  // namespace phri
