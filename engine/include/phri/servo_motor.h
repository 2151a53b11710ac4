// The robot's joint: a gearless brushless motor with a 0.5 m arm, driven by a cascaded
// position/velocity servo with torque feed-forward (the ODrive's control law), simulated at the
// physics step. The arm turns in the y-z plane about a horizontal axis along x; angle 0 hangs
// straight down and positive angles lift the tip towards +y:
//   tip = joint + L·(0, sin 2πθ, −cos 2πθ).
// Not thread-safe (it has state).
#pragma once

#include <Eigen/Dense>

#include "phri/impedance_controller.h"

namespace phri {

struct ServoParams {
  double arm_length = 0.5;        // m
  double inertia = 0.03;          // kg·m² about the joint (arm, rotor, rope clamp)
  double arm_mass = 0.3;          // kg, centre of mass at half the arm
  double friction = 0.02;         // viscous, N·m·s/rad
  double pos_gain = 25.0;         // (turns/s) per turn
  double vel_gain = 18.85;        // N·m per (turns/s): a 100 rad/s velocity loop at 0.03 kg·m²
  double torque_limit = 4.0;      // N·m
  double current_filter = 0.005;  // s, time constant of the measured current's low-pass
};

class ServoMotor {
 public:
  ServoMotor(const ServoParams& params, const Eigen::Vector3d& joint) : p_(params), joint_(joint) {}

  // Advances by h seconds under command cmd with load_torque (N·m, about the joint, from the
  // rope); gravity on the arm is added here. Semi-implicit Euler.
  void step(const MotorCommand& cmd, double load_torque, double h);

  double angle() const { return angle_; }        // turns
  double velocity() const { return velocity_; }  // turns/s
  // Torque the motor exerts now (N·m) and its low-passed value, what the current sensor sees.
  double torque() const { return torque_; }
  double filtered_torque() const { return filtered_torque_; }
  Eigen::Vector3d tip() const;
  // d tip / dθ per radian, so that the rope force F gives the joint torque F·tip_tangent().
  Eigen::Vector3d tip_tangent() const;
  const Eigen::Vector3d& joint() const { return joint_; }
  const ServoParams& params() const { return p_; }

 private:
  ServoParams p_;
  Eigen::Vector3d joint_;
  double angle_ = 0.0;
  double velocity_ = 0.0;
  double torque_ = 0.0;
  double filtered_torque_ = 0.0;
};

}  // namespace phri
