// A ZED2-like body tracker: turns the true skeleton into the 60-dim observation of
// docs/formats.md#dataset-folder (18 keypoints × (x, y, z), body centre position, body centre
// velocity), in metres and m/s. Its errors, each drawn from the trial's Rng:
// - noise: per keypoint and axis an AR(1) process (correlation 0.6 per frame, the tracker's
//   smoothing), larger along x (the camera's depth axis) and at the wrists and elbows;
// - outliers: a keypoint jumps for a single frame by N(0, 0.25 m) per axis;
// - drop-outs: a keypoint (wrists more often: occluded by the rope and blurred) or, more rarely,
//   the whole body is lost for a few frames. A lost value is reported as the last value the
//   tracker reported before the loss (held), so the CSV stays finite and the held keypoint's
//   velocity is zero; after a whole-body loss the centre and its velocity are held too.
// The centre is the mean of the 18 true keypoints; its velocity the tracker's smoothed finite
// difference. Reported values are rounded to 0.1 mm (0.1 mm/s), far below the noise, which
// keeps the CSV short. Not thread-safe (it has state).
#pragma once

#include <Eigen/Dense>
#include <array>

#include "phri/rng.h"
#include "phri/skeleton.h"

namespace phri {

constexpr int kObservationDim = 3 * kBodyKeypoints + 6;  // 60

struct TrackerParams {
  Eigen::Vector3d noise = Eigen::Vector3d(0.015, 0.008, 0.008);  // m, stationary std per axis
  double noise_correlation = 0.6;
  double outlier_rate = 0.001;            // per keypoint and frame
  double outlier_size = 0.25;             // m
  double dropout_rate = 0.001;            // drop-out starts per keypoint and frame (×2 at wrists)
  int dropout_min = 3, dropout_max = 20;  // frames
  double body_dropout_rate = 0.0015;      // whole-body drop-out starts per frame
  int body_dropout_min = 5, body_dropout_max = 30;
  double centre_noise = 0.01;       // m
  double velocity_noise = 0.03;     // m/s
  double velocity_smoothing = 0.5;  // EMA weight of the newest finite difference
  double resolution = 1e-4;         // reported values are multiples of this (m, m/s)
};

class BodyTracker {
 public:
  BodyTracker(const TrackerParams& params, double dt) : p_(params), dt_(dt) {}

  // The observation of one frame, written to out[0..59].
  void observe(const Keypoints& truth, Rng& rng, double* out);

 private:
  double keypoint_scale(int k) const;

  TrackerParams p_;
  double dt_;
  bool started_ = false;
  std::array<Eigen::Vector3d, kBodyKeypoints> noise_state_{};
  std::array<int, kBodyKeypoints> lost_for_{};  // frames left in a keypoint drop-out
  int body_lost_for_ = 0;
  std::array<double, kObservationDim> last_{};  // last reported observation
  Eigen::Vector3d last_centre_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_ = Eigen::Vector3d::Zero();
};

}  // namespace phri
