// Reference motions of the robot (paper Appendix B, Table param_motion): a repeated trapezoidal
// velocity profile for rope rotation and a cosine profile for rope swinging, in turns/s, and
// their Euler integration into the reference angle. Value types; safe to copy between threads.
#pragma once

#include <cmath>

namespace phri {

class VelocityProfile {
 public:
  enum class Kind { kTrapezoid, kCosine };

  // Rotation: ramp up over t_a, hold +v for t_c, ramp through zero to -v over 2·t_a, hold -v for
  // t_c, ramp back to 0 over t_a; repeated with period 4·t_a + 2·t_c (12 s at the defaults).
  static VelocityProfile Trapezoid(double v, double t_a = 1.0, double t_c = 4.0);
  // Swinging: v·cos(2π t / t_s), t_s = 0.6π s by default.
  static VelocityProfile Cosine(double v, double t_s = 0.6 * M_PI);

  // θ̇_ref at time t ≥ 0 (turns/s).
  double velocity(double t) const;
  // Length of one repetition of the profile (s).
  double period() const;
  Kind kind() const { return kind_; }
  double max_velocity() const { return v_; }

 private:
  VelocityProfile(Kind kind, double v, double a, double b) : kind_(kind), v_(v), a_(a), b_(b) {}
  Kind kind_;
  double v_;
  double a_;  // t_a (trapezoid) or t_s (cosine)
  double b_;  // t_c (trapezoid), unused for cosine
};

// θ_ref ← θ_ref + θ̇_ref·Δt (paper Appendix B), sampled at the control period. Step n reads the
// profile at t = n·Δt and returns the reference after the update; θ_ref starts at 0 turns.
class ReferenceGenerator {
 public:
  struct Sample {
    double angle;     // θ_ref, turns (counted over full turns without reset)
    double velocity;  // θ̇_ref, turns/s
  };

  ReferenceGenerator(const VelocityProfile& profile, double dt) : profile_(profile), dt_(dt) {}
  // The reference of the next control step.
  Sample next();

 private:
  VelocityProfile profile_;
  double dt_;
  long step_ = 0;
  double angle_ = 0.0;
};

}  // namespace phri
