#include "phri/servo_motor.h"

#include <algorithm>
#include <cmath>

namespace phri {
namespace {
constexpr double kGravity = 9.81;
constexpr double kTwoPi = 2.0 * M_PI;
}  // namespace

void ServoMotor::step(const MotorCommand& cmd, double load_torque, double h) {
  // Cascaded servo: velocity setpoint from the position error, torque from the velocity error.
  const double vel_setpoint = p_.pos_gain * (cmd.angle - angle_) + cmd.velocity;
  torque_ = std::clamp(p_.vel_gain * (vel_setpoint - velocity_) + cmd.torque, -p_.torque_limit,
                       p_.torque_limit);
  const double phi = kTwoPi * angle_;
  const double gravity = -p_.arm_mass * kGravity * 0.5 * p_.arm_length * std::sin(phi);
  const double omega = kTwoPi * velocity_;  // rad/s
  const double accel = (torque_ + load_torque + gravity - p_.friction * omega) / p_.inertia;
  velocity_ += h * accel / kTwoPi;
  angle_ += h * velocity_;
  filtered_torque_ += (torque_ - filtered_torque_) * (h / (p_.current_filter + h));
}

Eigen::Vector3d ServoMotor::tip() const {
  const double phi = kTwoPi * angle_;
  return joint_ + p_.arm_length * Eigen::Vector3d(0.0, std::sin(phi), -std::cos(phi));
}

Eigen::Vector3d ServoMotor::tip_tangent() const {
  const double phi = kTwoPi * angle_;
  return p_.arm_length * Eigen::Vector3d(0.0, std::cos(phi), std::sin(phi));
}

}  // namespace phri
