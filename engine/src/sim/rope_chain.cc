#include "phri/rope_chain.h"

#include <algorithm>
#include <cmath>

namespace phri {
namespace {
const Eigen::Vector3d kGravity(0.0, 0.0, -9.81);
}  // namespace

RopeChain::RopeChain(const RopeParams& params, const Eigen::Vector3d& robot_end,
                     const Eigen::Vector3d& human_end)
    : p_(params),
      segment_length_(params.length / (params.masses + 1)),
      node_mass_(params.mass / params.masses),
      pos_(params.masses),
      vel_(params.masses, Eigen::Vector3d::Zero()),
      force_(params.masses),
      robot_end_(robot_end),
      human_end_(human_end),
      robot_vel_(Eigen::Vector3d::Zero()),
      human_vel_(Eigen::Vector3d::Zero()) {
  // Parabola with the arc length of the rope: sag s with L ≈ D + 8s²/(3D).
  const double span = (human_end - robot_end).norm();
  const double extra = std::max(0.0, p_.length - span);
  const double sag = std::sqrt(3.0 * std::max(span, 1e-3) * extra / 8.0);
  for (int i = 0; i < p_.masses; ++i) {
    const double u = static_cast<double>(i + 1) / (p_.masses + 1);
    pos_[i] =
        robot_end + u * (human_end - robot_end) + Eigen::Vector3d(0, 0, -4 * sag * u * (1 - u));
  }
  // The parabola's uneven segments would start the rope with a jolt: relax it to its static
  // shape under heavy damping first (3 s at 1.2 kHz), then start from rest.
  const double drag = p_.air_drag;
  p_.air_drag = 20.0 * node_mass_;
  for (int i = 0; i < 3600; ++i) step(robot_end, human_end, 1.0 / 1200);
  p_.air_drag = drag;
  for (auto& v : vel_) v.setZero();
}

Eigen::Vector3d RopeChain::segment_force(const Eigen::Vector3d& a, const Eigen::Vector3d& va,
                                         const Eigen::Vector3d& b,
                                         const Eigen::Vector3d& vb) const {
  const Eigen::Vector3d d = b - a;
  const double len = d.norm();
  if (len <= segment_length_ || len < 1e-9) return Eigen::Vector3d::Zero();  // slack
  const Eigen::Vector3d dir = d / len;
  const double stretch_rate = dir.dot(vb - va);
  const double tension =
      std::max(0.0, p_.stiffness * (len - segment_length_) + p_.damping * stretch_rate);
  return tension * dir;
}

void RopeChain::step(const Eigen::Vector3d& robot_end, const Eigen::Vector3d& human_end, double h) {
  robot_vel_ = (robot_end - robot_end_) / h;
  human_vel_ = (human_end - human_end_) / h;
  robot_end_ = robot_end;
  human_end_ = human_end;
  const int n = p_.masses;
  for (int i = 0; i < n; ++i) force_[i] = node_mass_ * kGravity - p_.air_drag * vel_[i];
  // Segment 0 joins the robot's end to mass 0; segment n joins mass n-1 to the human's end.
  force_robot_ = segment_force(robot_end_, robot_vel_, pos_[0], vel_[0]);
  force_[0] -= force_robot_;
  for (int i = 0; i + 1 < n; ++i) {
    const Eigen::Vector3d f = segment_force(pos_[i], vel_[i], pos_[i + 1], vel_[i + 1]);
    force_[i] += f;
    force_[i + 1] -= f;
  }
  force_human_ = segment_force(human_end_, human_vel_, pos_[n - 1], vel_[n - 1]);
  force_[n - 1] -= force_human_;
  for (int i = 0; i < n; ++i) {
    vel_[i] += (h / node_mass_) * force_[i];
    pos_[i] += h * vel_[i];
  }
}

}  // namespace phri
