#include "phri/human_partner.h"

#include <algorithm>
#include <cmath>

namespace phri {

HumanPartner::HumanPartner(const HandParams& params, double h, double angle0)
    : p_(params),
      h_(h),
      history_(static_cast<size_t>(std::ceil(std::max(params.reaction_delay, 0.0) / h)) + 2,
               angle0),
      delay_steps_(history_.size() - 2),
      alpha_(angle0),
      pos_(intended(angle0)) {}

Eigen::Vector3d HumanPartner::intended(double alpha) const {
  const double phi = 2.0 * M_PI * alpha;
  return p_.centre + p_.radius * Eigen::Vector3d(0.0, std::sin(phi), -std::cos(phi)) + wander_;
}

void HumanPartner::update_wander(double dt, Rng& rng) {
  // Ornstein-Uhlenbeck at the control period, stationary std p_.noise per axis.
  const double a = std::exp(-dt / p_.noise_time);
  const double s = p_.noise * std::sqrt(1.0 - a * a);
  for (int k = 0; k < 3; ++k) wander_[k] = a * wander_[k] + s * rng.normal();
}

void HumanPartner::step(double robot_angle, const Eigen::Vector3d& rope_force) {
  head_ = (head_ + 1) % history_.size();
  history_[head_] = robot_angle;
  const size_t n = history_.size();
  const double seen = history_[(head_ + n - delay_steps_) % n];
  const double seen_before = history_[(head_ + n - delay_steps_ - 1) % n];
  const double seen_vel = (seen - seen_before) / h_;
  // Second-order tracking of the delayed angle with velocity anticipation and tempo.
  const double w = 2.0 * M_PI * p_.tracking_hz;
  const double accel = w * w * (seen + p_.anticipation * seen_vel - alpha_) +
                       2.0 * p_.tracking_damping * w * (p_.tempo * seen_vel - alpha_vel_);
  alpha_vel_ += h_ * accel;
  alpha_ += h_ * alpha_vel_;
  // The hand: a compliant arm pulled towards the intended position, and by the rope.
  const Eigen::Vector3d target = intended(alpha_);
  const double phi = 2.0 * M_PI * alpha_;
  const Eigen::Vector3d target_vel =
      (2.0 * M_PI * alpha_vel_ * p_.radius) * Eigen::Vector3d(0.0, std::cos(phi), std::sin(phi));
  const Eigen::Vector3d force =
      p_.stiffness * (target - pos_) + p_.damping * (target_vel - vel_) + rope_force;
  vel_ += (h_ / p_.mass) * force;
  pos_ += h_ * vel_;
}

}  // namespace phri
