#include "phri/body_tracker.h"

#include <cmath>

namespace phri {
namespace {

int uniform_int(Rng& rng, int lo, int hi) {
  return lo + static_cast<int>(rng.below(static_cast<uint64_t>(hi - lo + 1)));
}

bool is_wrist(int k) {
  return k == body18::kRWrist || k == body18::kLWrist;
}

}  // namespace

double BodyTracker::keypoint_scale(int k) const {
  switch (k) {
    case body18::kRWrist:
    case body18::kLWrist:
    case body18::kRElbow:
    case body18::kLElbow:
      return 1.4;
    case body18::kRAnkle:
    case body18::kLAnkle:
      return 1.2;
    case body18::kNose:
    case body18::kREye:
    case body18::kLEye:
    case body18::kREar:
    case body18::kLEar:
      return 0.7;
    default:
      return 1.0;
  }
}

void BodyTracker::observe(const Keypoints& truth, Rng& rng, double* out) {
  const double rho = p_.noise_correlation, innovation = std::sqrt(1.0 - rho * rho);
  // True centre and its smoothed velocity, updated every frame (the tracker keeps tracking).
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& q : truth) centre += q;
  centre /= kBodyKeypoints;
  if (started_) {
    velocity_ += p_.velocity_smoothing * ((centre - last_centre_) / dt_ - velocity_);
  }
  last_centre_ = centre;

  if (started_ && body_lost_for_ == 0 && rng.uniform() < p_.body_dropout_rate) {
    body_lost_for_ = uniform_int(rng, p_.body_dropout_min, p_.body_dropout_max);
  }
  for (int k = 0; k < kBodyKeypoints; ++k) {
    // Every random draw happens every frame, so a drop-out does not shift later noise.
    Eigen::Vector3d& n = noise_state_[k];
    for (int a = 0; a < 3; ++a) {
      const double s = p_.noise[a] * keypoint_scale(k);
      n[a] = started_ ? rho * n[a] + innovation * s * rng.normal() : s * rng.normal();
    }
    const bool outlier = rng.uniform() < p_.outlier_rate;
    Eigen::Vector3d jump(rng.normal(), rng.normal(), rng.normal());
    const double drop_rate = p_.dropout_rate * (is_wrist(k) ? 2.0 : 1.0);
    const bool starts_drop = rng.uniform() < drop_rate;
    const int drop_len = uniform_int(rng, p_.dropout_min, p_.dropout_max);
    if (started_ && lost_for_[k] == 0 && starts_drop) lost_for_[k] = drop_len;
    if (started_ && (lost_for_[k] > 0 || body_lost_for_ > 0)) {
      if (lost_for_[k] > 0) --lost_for_[k];
      continue;  // held: last_ keeps the keypoint's last reported value
    }
    Eigen::Vector3d q = truth[k] + n;
    if (outlier) q += p_.outlier_size * jump;
    for (int a = 0; a < 3; ++a) last_[3 * k + a] = q[a];
  }
  Eigen::Vector3d cn(rng.normal(), rng.normal(), rng.normal());
  Eigen::Vector3d vn(rng.normal(), rng.normal(), rng.normal());
  if (!started_ || body_lost_for_ == 0) {
    for (int a = 0; a < 3; ++a) {
      last_[54 + a] = centre[a] + p_.centre_noise * cn[a];
      last_[57 + a] = velocity_[a] + p_.velocity_noise * vn[a];
    }
  }
  if (body_lost_for_ > 0) --body_lost_for_;
  started_ = true;
  const double scale = std::round(1.0 / p_.resolution);
  for (int i = 0; i < kObservationDim; ++i) out[i] = std::round(last_[i] * scale) / scale;
}

}  // namespace phri
