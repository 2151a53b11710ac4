#include "phri/skeleton.h"

#include <algorithm>
#include <cmath>

namespace phri {
namespace {

// Body frame: forward f, left l, up z; point (a, b, c) in units of the height.
struct Frame {
  Eigen::Vector3d origin, f, l;
  Eigen::Vector3d at(double a, double b, double c, double height) const {
    return origin + height * (a * f + b * l + Eigen::Vector3d(0, 0, c));
  }
};

Frame body_frame(const BodyShape& shape) {
  const double c = std::cos(shape.heading), s = std::sin(shape.heading);
  return {Eigen::Vector3d(shape.stance.x(), shape.stance.y(), 0.0), Eigen::Vector3d(c, s, 0),
          Eigen::Vector3d(-s, c, 0)};
}

Eigen::Vector3d yaw_about(const Eigen::Vector3d& p, const Eigen::Vector3d& pivot, double yaw) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  const Eigen::Vector3d d = p - pivot;
  return pivot + Eigen::Vector3d(c * d.x() - s * d.y(), s * d.x() + c * d.y(), d.z());
}

}  // namespace

Eigen::Vector3d BodyShape::rest_shoulder(Arm arm) const {
  const double side = arm == Arm::kLeft ? 1.0 : -1.0;
  return body_frame(*this).at(0.0, side * 0.129, 0.818, height);
}

Eigen::Vector3d two_link_elbow(const Eigen::Vector3d& s, const Eigen::Vector3d& w, double l1,
                               double l2, const Eigen::Vector3d& pole, Eigen::Vector3d* wrist) {
  Eigen::Vector3d d = w - s;
  double len = d.norm();
  const Eigen::Vector3d u = len > 1e-9 ? Eigen::Vector3d(d / len) : Eigen::Vector3d(0, 0, -1);
  const double lo = std::abs(l1 - l2) + 1e-6, hi = l1 + l2 - 1e-6;
  len = std::clamp(len, lo, hi);
  *wrist = s + len * u;
  // Law of cosines: distance along u to the elbow's foot, and the elbow's offset from the line.
  const double a = (l1 * l1 - l2 * l2 + len * len) / (2.0 * len);
  const double r = std::sqrt(std::max(0.0, l1 * l1 - a * a));
  Eigen::Vector3d n = pole - pole.dot(u) * u;
  if (n.norm() < 1e-9) n = u.unitOrthogonal();
  return s + a * u + r * n.normalized();
}

Keypoints body_keypoints(const BodyShape& shape, Arm active, const BodyMotion& motion) {
  const Frame fr = body_frame(shape);
  const double H = shape.height;
  Keypoints k;
  // Legs and pelvis: feet planted, hips and knees share part of the upper body's lean.
  const Eigen::Vector3d lean_xy(motion.lean.x(), motion.lean.y(), 0.0);
  const Eigen::Vector3d hip_shift = 0.3 * lean_xy + Eigen::Vector3d(0, 0, 0.6 * motion.lean.z());
  const Eigen::Vector3d knee_shift = 0.12 * lean_xy + Eigen::Vector3d(0, 0, 0.3 * motion.lean.z());
  for (int side = 0; side < 2; ++side) {
    const double y = side == 0 ? -1.0 : 1.0;  // right, left
    const int hip = side == 0 ? body18::kRHip : body18::kLHip;
    k[hip] = fr.at(0.0, y * 0.055, 0.53, H) + hip_shift;
    k[hip + 1] = fr.at(0.01, y * 0.06, 0.285, H) + knee_shift;
    k[hip + 2] = fr.at(-0.01, y * 0.065, 0.039, H);
  }
  const Eigen::Vector3d pelvis = 0.5 * (k[body18::kRHip] + k[body18::kLHip]);
  // Upper body: rest pose, yawed about the pelvis, displaced by the lean.
  auto upper = [&](double a, double b, double c) -> Eigen::Vector3d {
    return yaw_about(fr.at(a, b, c, H), pelvis, motion.torso_yaw) + motion.lean;
  };
  k[body18::kNeck] = upper(0.0, 0.0, 0.818);
  k[body18::kRShoulder] = upper(0.0, -0.129, 0.818);
  k[body18::kLShoulder] = upper(0.0, 0.129, 0.818);
  // Head: yawed and pitched about a centre above the neck.
  const Eigen::Vector3d head = upper(0.0, 0.0, 0.91);
  const double yaw = shape.heading + motion.torso_yaw + motion.head_yaw;
  const Eigen::Vector3d hf(std::cos(yaw), std::sin(yaw), 0.0), hl(-std::sin(yaw), std::cos(yaw), 0);
  const double cp = std::cos(motion.head_pitch), sp = std::sin(motion.head_pitch);
  auto face = [&](double a, double b, double c) -> Eigen::Vector3d {
    // Pitch rotates the forward and up offsets about the head's left axis.
    const double fwd = a * cp + c * sp, up = -a * sp + c * cp;
    return head + H * (fwd * hf + b * hl + Eigen::Vector3d(0, 0, up));
  };
  k[body18::kNose] = face(0.06, 0.0, 0.005);
  k[body18::kREye] = face(0.05, -0.018, 0.025);
  k[body18::kLEye] = face(0.05, 0.018, 0.025);
  k[body18::kREar] = face(0.0, -0.045, 0.015);
  k[body18::kLEar] = face(0.0, 0.045, 0.015);
  // Arms by two-link IK. The active wrist sits behind the grip along the reach direction;
  // elbows bend down and out (active) or slightly back (passive).
  const double l1 = shape.upper_arm(), l2 = shape.forearm();
  for (Arm arm : {Arm::kRight, Arm::kLeft}) {
    const double side = arm == Arm::kLeft ? 1.0 : -1.0;
    const int shoulder = arm == Arm::kLeft ? body18::kLShoulder : body18::kRShoulder;
    const Eigen::Vector3d s = k[shoulder];
    Eigen::Vector3d target, pole;
    if (arm == active) {
      const Eigen::Vector3d reach = (motion.active_grip - s).normalized();
      target = motion.active_grip - shape.wrist_to_grip() * reach;
      pole = Eigen::Vector3d(0, 0, -1) + 0.4 * side * fr.l - 0.2 * fr.f;
    } else {
      target = s + H * (0.03 * fr.f + side * 0.02 * fr.l + Eigen::Vector3d(0, 0, -0.315)) +
               motion.passive_wrist;
      pole = -fr.f + 0.3 * side * fr.l;
    }
    Eigen::Vector3d wrist;
    k[shoulder + 1] = two_link_elbow(s, target, l1, l2, pole, &wrist);
    k[shoulder + 2] = wrist;
  }
  return k;
}

}  // namespace phri
