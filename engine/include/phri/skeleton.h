// The human's body as a ZED2 BODY_18 skeleton (docs/formats.md#dataset-folder order: nose, neck,
// r-shoulder, r-elbow, r-wrist, l-shoulder, l-elbow, l-wrist, r-hip, r-knee, r-ankle, l-hip,
// l-knee, l-ankle, r-eye, l-eye, r-ear, l-ear) in the world frame (z up, x from the human towards
// the robot, so +y is the human's left). Segment lengths scale with body height (anthropometric
// fractions after Drillis & Contini). Arms are placed by two-link inverse kinematics; the torso,
// hips and head are displaced by a lean, a yaw and a gaze. Pure functions over value types.
#pragma once

#include <Eigen/Dense>
#include <array>

namespace phri {

enum class Arm { kLeft, kRight };

constexpr int kBodyKeypoints = 18;
using Keypoints = std::array<Eigen::Vector3d, kBodyKeypoints>;

namespace body18 {
enum : int {
  kNose,
  kNeck,
  kRShoulder,
  kRElbow,
  kRWrist,
  kLShoulder,
  kLElbow,
  kLWrist,
  kRHip,
  kRKnee,
  kRAnkle,
  kLHip,
  kLKnee,
  kLAnkle,
  kREye,
  kLEye,
  kREar,
  kLEar
};
// The wrist keypoint of an arm.
inline int wrist(Arm arm) {
  return arm == Arm::kLeft ? kLWrist : kRWrist;
}
}  // namespace body18

struct BodyShape {
  double height = 1.75;                              // m
  Eigen::Vector2d stance = Eigen::Vector2d::Zero();  // floor point under the pelvis (x, y)
  double heading = 0.0;                              // yaw, rad; 0 faces +x
  double upper_arm() const { return 0.186 * height; }
  double forearm() const { return 0.146 * height; }  // elbow to wrist
  double wrist_to_grip() const { return 0.05 * height; }
  // Shoulder of an arm in the upright rest pose (world).
  Eigen::Vector3d rest_shoulder(Arm arm) const;
};

// What moves the body away from its rest pose at one instant.
struct BodyMotion {
  Eigen::Vector3d lean = Eigen::Vector3d::Zero();  // displacement of the shoulders/head, m
  double torso_yaw = 0.0;                          // rad, about the vertical through the pelvis
  double head_yaw = 0.0;                           // rad, on top of the torso's yaw
  double head_pitch = 0.0;                         // rad, positive looks down
  Eigen::Vector3d active_grip = Eigen::Vector3d::Zero();    // where the active hand holds the rope
  Eigen::Vector3d passive_wrist = Eigen::Vector3d::Zero();  // passive wrist target, relative to
                                                            // its rest position under the shoulder
};

// Elbow of a two-link arm (lengths l1, l2) from shoulder s reaching for w; the elbow bends
// towards pole. Out-of-reach targets are pulled onto the reachable shell, and *wrist gets
// the wrist actually reached.
Eigen::Vector3d two_link_elbow(const Eigen::Vector3d& s, const Eigen::Vector3d& w, double l1,
                               double l2, const Eigen::Vector3d& pole, Eigen::Vector3d* wrist);

// The 18 keypoints of the body of `shape` holding the rope with `active` under `motion`.
Keypoints body_keypoints(const BodyShape& shape, Arm active, const BodyMotion& motion);

}  // namespace phri
