#include "phri/impedance_controller.h"

#include <gtest/gtest.h>

#include <cmath>

#include "phri/servo_motor.h"
#include "phri/velocity_profile.h"

namespace phri {
namespace {

TEST(ImpedanceController, OneStepByHand) {
  // Table param_motor: m = 1, c = 50, k = 25, η = 0.9, μ = 0.5; κ = 0.0306, Δt = 1/30.
  ImpedanceController ctl;
  ctl.set_mean_torque(0.2);
  // θ = 1.0, θ̇ = 0.5, i = 10 A, θ_ref = 1.1, θ̇_ref = 0.8:
  //   τ_i = 0.306, τ̄ = 0.9·0.2 + 0.1·0.306 = 0.2106, τ = 0.0954
  //   θ̈ = 0.0954 − 50·(0.5 − 0.8) − 25·(1.0 − 1.1) = 17.5954
  //   θ̇_cmd = 0.5 + 17.5954/30 = 1.086513333…, θ_cmd = 1 + θ̇_cmd/30 = 1.036217111…
  //   τ_cmd = −0.5·0.0954 = −0.0477
  const MotorCommand cmd = ctl.step(1.0, 0.5, 10.0, 1.1, 0.8);
  EXPECT_NEAR(ctl.mean_torque(), 0.2106, 1e-12);
  EXPECT_NEAR(ctl.external_torque(), 0.0954, 1e-12);
  EXPECT_NEAR(cmd.velocity, 1.0865133333333333, 1e-12);
  EXPECT_NEAR(cmd.angle, 1.0362171111111111, 1e-12);
  EXPECT_NEAR(cmd.torque, -0.0477, 1e-12);
}

TEST(ImpedanceController, SecondStepCarriesTheAverage) {
  ImpedanceController ctl;
  ctl.set_mean_torque(0.2);
  ctl.step(1.0, 0.5, 10.0, 1.1, 0.8);
  // τ̄ = 0.9·0.2106 + 0.1·0 = 0.18954, τ = −0.18954; at the reference: θ̈ = τ.
  const MotorCommand cmd = ctl.step(2.0, 0.0, 0.0, 2.0, 0.0);
  EXPECT_NEAR(ctl.external_torque(), -0.18954, 1e-12);
  EXPECT_NEAR(cmd.velocity, -0.18954 / 30, 1e-12);
  EXPECT_NEAR(cmd.angle, 2.0 - 0.18954 / 900, 1e-12);
  EXPECT_NEAR(cmd.torque, 0.09477, 1e-12);
}

TEST(ImpedanceController, FirstSampleStartsTheAverage) {
  ImpedanceController ctl;
  const MotorCommand cmd = ctl.step(0.0, 0.0, 40.0, 0.0, 0.0);
  EXPECT_DOUBLE_EQ(ctl.external_torque(), 0.0);
  EXPECT_DOUBLE_EQ(cmd.torque, 0.0);
  EXPECT_NEAR(ctl.mean_torque(), 40.0 * 0.0306, 1e-12);
}

TEST(ImpedanceController, ConstantTorqueFadesOut) {
  // The EMA detrending treats a steady exerted torque as internal: τ → 0.
  ImpedanceController ctl;
  ctl.set_mean_torque(0.0);
  for (int n = 0; n < 200; ++n) ctl.step(0.0, 0.0, 30.0, 0.0, 0.0);
  EXPECT_NEAR(ctl.external_torque(), 0.0, 1e-6);
}

TEST(ImpedanceController, IdealMotorTracksTheReference) {
  // With a motor that reaches every command, the virtual impedance settles onto the
  // reference: the discrete loop's poles (≈0.98 and ≈−0.68) are inside the unit circle.
  ImpedanceController ctl;
  ReferenceGenerator ref(VelocityProfile::Cosine(1.0), 1.0 / 30);
  double angle = 0.3, velocity = 0;
  double worst_late = 0;
  for (int n = 0; n < 900; ++n) {
    const auto r = ref.next();
    const MotorCommand c = ctl.step(angle, velocity, 0.0, r.angle, r.velocity);
    angle = c.angle;
    velocity = c.velocity;
    ASSERT_TRUE(std::isfinite(angle));
    if (n > 600) worst_late = std::max(worst_late, std::abs(angle - r.angle));
  }
  EXPECT_LT(worst_late, 0.05);
}

TEST(ImpedanceController, ALoadTowardsPlusThetaGivesANegativeTau) {
  // Appendix A's sign: τ_i = κ·i is the torque the motor exerts, positive towards +θ like the
  // load. Holding the arm against a load that pulls towards +θ, the motor exerts the opposite,
  // so τ goes negative; τ_cmd = −μ·τ then pushes with the load (weakening the resistance) and
  // the arm yields towards +θ while τ fades.
  ServoMotor motor(ServoParams{}, Eigen::Vector3d::Zero());
  ImpedanceController ctl;
  const double load = 0.3, h = 1.0 / 1200;
  double tau_after_step = 0, torque_after_step = 0;
  for (int n = 0; n < 120; ++n) {
    const MotorCommand cmd = ctl.step(motor.angle(), motor.velocity(),
                                      motor.filtered_torque() / ctl.params().kappa, 0.0, 0.0);
    if (n == 61) {
      tau_after_step = ctl.external_torque();
      torque_after_step = cmd.torque;
    }
    for (int s = 0; s < 40; ++s) motor.step(cmd, n >= 60 ? load : 0.0, h);
  }
  EXPECT_LT(tau_after_step, -0.5 * load);
  EXPECT_GT(torque_after_step, 0.25 * load);
  EXPECT_GT(motor.angle(), 0.001);
  EXPECT_LT(std::abs(ctl.external_torque()), 0.1 * load);
}

}  // namespace
}  // namespace phri
