#include "phri/impedance_controller.h"

namespace phri {

MotorCommand ImpedanceController::step(double angle, double velocity, double current,
                                       double angle_ref, double velocity_ref) {
  const double exerted = p_.kappa * current;  // τ_i = κ·i
  if (!has_mean_) {
    mean_ = exerted;
    has_mean_ = true;
  }
  mean_ = p_.eta * mean_ + (1.0 - p_.eta) * exerted;  // τ̄ ← η·τ̄ + (1−η)·τ_i
  tau_ = exerted - mean_;                             // τ = τ_i − τ̄
  const double accel =
      (tau_ - p_.c * (velocity - velocity_ref) - p_.k * (angle - angle_ref)) / p_.m;
  MotorCommand cmd;
  cmd.velocity = velocity + accel * p_.dt;   // θ̇_cmd = θ̇ + θ̈·Δt
  cmd.angle = angle + cmd.velocity * p_.dt;  // θ_cmd = θ + θ̇_cmd·Δt
  cmd.torque = -p_.mu * tau_;                // τ_cmd = −μ·τ
  return cmd;
}

}  // namespace phri
