// The human partner's hand in the rope task: it follows the robot's arm through the rope with a
// reaction delay, a partial anticipation of the robot's velocity, a personal tempo and a gain
// (the radius of the hand's circle relative to the robot's arm), and yields to the rope's pull
// through the arm's compliance. Simulated at the physics step. Not thread-safe (it has state).
#pragma once

#include <Eigen/Dense>
#include <vector>

#include "phri/rng.h"

namespace phri {

struct HandParams {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // centre of the hand's motion, world (m)
  double radius = 0.2;           // m, the hand's radius for a full turn of the robot
  double reaction_delay = 0.18;  // s, how late the human perceives the robot's angle
  double anticipation = 0.12;    // s, velocity lead that offsets part of the delay
  double tempo = 1.0;            // scale of the velocity feed-forward (personal tempo)
  double tracking_hz = 2.0;      // bandwidth of the human's angle tracking
  double tracking_damping = 0.8;
  double mass = 1.0;         // effective hand/forearm mass, kg
  double stiffness = 250.0;  // N/m, arm compliance towards the intended hand position
  double damping = 30.0;     // N·s/m
  double noise = 0.01;       // m, std of the slow wander of the intended hand position
  double noise_time = 0.5;   // s, correlation time of that wander
};

class HumanPartner {
 public:
  // h is the physics step. The hand starts at rest at the intended position for the robot
  // angle angle0 (turns), which also fills the perceived history.
  HumanPartner(const HandParams& params, double h, double angle0);

  // Advances one physics step: perceives the robot angle (turns), moves under the rope force on
  // the hand (N).
  void step(double robot_angle, const Eigen::Vector3d& rope_force);
  // Once per control period: draws the next value of the intended position's wander.
  void update_wander(double dt, Rng& rng);

  const Eigen::Vector3d& hand() const { return pos_; }
  const Eigen::Vector3d& hand_velocity() const { return vel_; }
  // The human's running estimate of the robot's angle (turns).
  double tracked_angle() const { return alpha_; }
  const HandParams& params() const { return p_; }

 private:
  Eigen::Vector3d intended(double alpha) const;

  HandParams p_;
  double h_;
  std::vector<double> history_;  // robot angle per physics step, ring buffer
  size_t head_ = 0;
  size_t delay_steps_;
  double alpha_, alpha_vel_ = 0.0;
  Eigen::Vector3d wander_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d pos_, vel_ = Eigen::Vector3d::Zero();
};

}  // namespace phri
