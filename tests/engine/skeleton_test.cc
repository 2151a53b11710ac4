#include "phri/skeleton.h"

#include <gtest/gtest.h>

#include "phri/body_tracker.h"
#include "phri/rng.h"

namespace phri {
namespace {

TEST(TwoLinkIk, KeepsSegmentLengthsAndReachesTheTarget) {
  const Eigen::Vector3d s(0, 0, 1.4), w(0.3, 0.1, 1.1), pole(0, 0, -1);
  Eigen::Vector3d wrist;
  const Eigen::Vector3d e = two_link_elbow(s, w, 0.33, 0.26, pole, &wrist);
  EXPECT_NEAR((e - s).norm(), 0.33, 1e-9);
  EXPECT_NEAR((wrist - e).norm(), 0.26, 1e-9);
  EXPECT_NEAR((wrist - w).norm(), 0.0, 1e-9);
  // The elbow bends towards the pole: below the shoulder-wrist line.
  const Eigen::Vector3d mid = 0.5 * (s + w);
  EXPECT_LT(e.z(), mid.z());
}

TEST(TwoLinkIk, OutOfReachIsPulledOntoTheShell) {
  const Eigen::Vector3d s(0, 0, 1.4), w(2.0, 0, 1.4);
  Eigen::Vector3d wrist;
  const Eigen::Vector3d e = two_link_elbow(s, w, 0.33, 0.26, Eigen::Vector3d(0, 0, -1), &wrist);
  EXPECT_NEAR((wrist - s).norm(), 0.59, 1e-5);
  EXPECT_NEAR(wrist.y(), 0.0, 1e-9);
  EXPECT_GT(wrist.x(), 0.58);
  EXPECT_NEAR((e - s).norm(), 0.33, 1e-9);
}

TEST(BodyKeypoints, UprightBodyInBody18Order) {
  BodyShape b;
  b.height = 1.8;
  BodyMotion m;
  m.active_grip = b.rest_shoulder(Arm::kLeft) + Eigen::Vector3d(0.3, 0.0, -0.25);
  const Keypoints k = body_keypoints(b, Arm::kLeft, m);
  EXPECT_NEAR(k[body18::kNeck].z(), 0.818 * 1.8, 1e-9);
  EXPECT_GT(k[body18::kNose].z(), k[body18::kNeck].z());
  EXPECT_GT(k[body18::kNose].x(), k[body18::kNeck].x());  // faces +x, towards the robot
  EXPECT_GT(k[body18::kLShoulder].y(), 0.0);              // +y is the human's left
  EXPECT_LT(k[body18::kRShoulder].y(), 0.0);
  EXPECT_LT(k[body18::kLAnkle].z(), 0.1);
  EXPECT_GT(k[body18::kLHip].z(), k[body18::kLKnee].z());
  EXPECT_GT(k[body18::kLEye].y(), k[body18::kREye].y());
  // Arm lengths are kept by the IK, for both arms.
  for (int s : {body18::kRShoulder, body18::kLShoulder}) {
    EXPECT_NEAR((k[s + 1] - k[s]).norm(), b.upper_arm(), 1e-9);
    EXPECT_NEAR((k[s + 2] - k[s + 1]).norm(), b.forearm(), 1e-9);
  }
  // The active wrist is behind the grip, the passive one hangs by the hip.
  EXPECT_NEAR((k[body18::kLWrist] - m.active_grip).norm(), b.wrist_to_grip(), 1e-6);
  EXPECT_LT(k[body18::kRWrist].z(), k[body18::kRHip].z() + 0.1);
}

TEST(BodyKeypoints, HeadingAndStanceMoveTheWholeBody) {
  BodyShape a, b;
  b.stance = Eigen::Vector2d(0.2, -0.1);
  BodyMotion m;
  m.active_grip = a.rest_shoulder(Arm::kRight) + Eigen::Vector3d(0.3, 0, -0.2);
  const Keypoints ka = body_keypoints(a, Arm::kRight, m);
  m.active_grip += Eigen::Vector3d(0.2, -0.1, 0);
  const Keypoints kb = body_keypoints(b, Arm::kRight, m);
  for (int i = 0; i < kBodyKeypoints; ++i) {
    EXPECT_NEAR((kb[i] - ka[i] - Eigen::Vector3d(0.2, -0.1, 0)).norm(), 0.0, 1e-9) << i;
  }
}

TEST(BodyTracker, NoiseLevelAndHeldDropOuts) {
  BodyShape b;
  BodyMotion m;
  m.active_grip = b.rest_shoulder(Arm::kLeft) + Eigen::Vector3d(0.3, 0, -0.2);
  const Keypoints truth = body_keypoints(b, Arm::kLeft, m);
  TrackerParams p;
  p.outlier_rate = p.dropout_rate = p.body_dropout_rate = 0.0;
  BodyTracker clean(p, 1.0 / 30);
  Rng rng(5);
  double sx = 0, sz = 0;
  const int n = 3000;
  double obs[kObservationDim];
  for (int t = 0; t < n; ++t) {
    clean.observe(truth, rng, obs);
    sx += std::pow(obs[3 * body18::kNeck] - truth[body18::kNeck].x(), 2);
    sz += std::pow(obs[3 * body18::kNeck + 2] - truth[body18::kNeck].z(), 2);
    for (int i = 0; i < kObservationDim; ++i) ASSERT_TRUE(std::isfinite(obs[i]));
  }
  EXPECT_NEAR(std::sqrt(sx / n), 0.015, 0.003);  // depth (x) is the noisiest axis
  EXPECT_NEAR(std::sqrt(sz / n), 0.008, 0.002);

  // With certain drop-outs every keypoint is held at its first report for ≥ 3 frames.
  p.dropout_rate = 1.0;
  p.dropout_min = 3;
  p.dropout_max = 3;
  BodyTracker lossy(p, 1.0 / 30);
  double first[kObservationDim], later[kObservationDim];
  lossy.observe(truth, rng, first);
  for (int t = 0; t < 3; ++t) {
    lossy.observe(truth, rng, later);
    for (int i = 0; i < 54; ++i) EXPECT_EQ(later[i], first[i]) << "frame " << t << " value " << i;
  }
}

}  // namespace
}  // namespace phri
