// The robot's virtual-impedance controller (paper Appendix A, Table param_motor). Each control
// period it turns the encoder reading (θ, θ̇), the measured motor current i and the reference
// (θ_ref, θ̇_ref) into the motor's three commands:
//   τ_i = κ·i,  τ̄ ← η·τ̄ + (1−η)·τ_i,  τ = τ_i − τ̄
//   θ̈ = (τ − c·(θ̇ − θ̇_ref) − k·(θ − θ_ref)) / m
//   θ̇_cmd = θ̇ + θ̈·Δt,  θ_cmd = θ + θ̇_cmd·Δt,  τ_cmd = −μ·τ
// Angles in turns, velocities in turns/s, torques in N·m. Not thread-safe (it has state).
#pragma once

namespace phri {

struct ImpedanceParams {
  double m = 1.0;          // virtual inertia
  double c = 50.0;         // virtual damping
  double k = 25.0;         // virtual spring
  double eta = 0.9;        // EMA smoothing factor of the exerted torque
  double mu = 0.5;         // anti-resistance gain
  double kappa = 0.0306;   // motor torque constant (N·m/A), D5065 (8.27 / 270 KV)
  double dt = 1.0 / 30.0;  // control period (s)
};

// What the controller sends the motor driver for the next control period.
struct MotorCommand {
  double angle = 0.0;     // θ_cmd, turns
  double velocity = 0.0;  // θ̇_cmd, turns/s
  double torque = 0.0;    // τ_cmd, N·m (feed-forward)
};

class ImpedanceController {
 public:
  explicit ImpedanceController(const ImpedanceParams& params = {}) : p_(params) {}

  // Sets τ̄ before the first step. Without it, the first step takes τ̄ = τ_i (so τ starts at 0
  // instead of jumping by the torque that holds the arm at rest).
  void set_mean_torque(double mean) {
    mean_ = mean;
    has_mean_ = true;
  }

  // One control step (the equations above); returns the new command.
  MotorCommand step(double angle, double velocity, double current, double angle_ref,
                    double velocity_ref);

  // τ of the last step (N·m): the EMA-detrended exerted torque, the controller's external torque.
  // It is the motor's torque, positive towards +θ: a load pulling the arm towards +θ, which the
  // servo resists, makes it negative (and τ_cmd = −μ·τ positive, with the load).
  double external_torque() const { return tau_; }
  // τ̄ after the last step (N·m).
  double mean_torque() const { return mean_; }
  const ImpedanceParams& params() const { return p_; }

 private:
  ImpedanceParams p_;
  double mean_ = 0.0;
  bool has_mean_ = false;
  double tau_ = 0.0;
};

}  // namespace phri
