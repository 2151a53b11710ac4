// A rope as a lumped-mass chain under gravity: n interior point masses joined by n+1
// tension-only spring-damper segments, its two ends held by the robot's arm tip and the human's
// hand (positions set from outside each step). Semi-implicit Euler with segment damping and a
// little air drag; stable at the default 1.2 kHz step (highest mode ω·h ≈ 0.5). z is up.
// Not thread-safe (it has state).
#pragma once

#include <Eigen/Dense>
#include <vector>

namespace phri {

struct RopeParams {
  int masses = 8;             // interior point masses
  double length = 1.85;       // natural length, m
  double mass = 0.3;          // total, kg
  double stiffness = 1500.0;  // per segment, N/m
  double damping = 3.0;       // per segment, along its axis, N·s/m
  double air_drag = 0.05;     // per mass, N·s/m
};

class RopeChain {
 public:
  // Lays the rope between the two ends with a parabolic sag and relaxes it to rest (3 s of
  // heavily damped physics), so that it starts hanging still in its static shape.
  RopeChain(const RopeParams& params, const Eigen::Vector3d& robot_end,
            const Eigen::Vector3d& human_end);

  // Advances by h with the ends at the given positions (they move kinematically).
  void step(const Eigen::Vector3d& robot_end, const Eigen::Vector3d& human_end, double h);

  // Force the rope exerts on the robot's end and on the human's end (N), from the last step.
  const Eigen::Vector3d& force_on_robot() const { return force_robot_; }
  const Eigen::Vector3d& force_on_human() const { return force_human_; }
  // Tension of the segment at the robot's end (N).
  double robot_tension() const { return force_robot_.norm(); }
  // Interior masses, robot side first.
  const std::vector<Eigen::Vector3d>& positions() const { return pos_; }
  const std::vector<Eigen::Vector3d>& velocities() const { return vel_; }

 private:
  // Force of the segment from a to b on a (tension only, with damping while taut).
  Eigen::Vector3d segment_force(const Eigen::Vector3d& a, const Eigen::Vector3d& va,
                                const Eigen::Vector3d& b, const Eigen::Vector3d& vb) const;

  RopeParams p_;
  double segment_length_;
  double node_mass_;
  std::vector<Eigen::Vector3d> pos_, vel_, force_;
  Eigen::Vector3d robot_end_, human_end_, robot_vel_, human_vel_;
  Eigen::Vector3d force_robot_ = Eigen::Vector3d::Zero(), force_human_ = Eigen::Vector3d::Zero();
};

}  // namespace phri
