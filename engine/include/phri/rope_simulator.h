// The rope rotation/swinging experiment of the paper (§IV.A, Appendices A-B;
// docs/formats.md#dataset-folder) as a simulator that writes datasets. One trial couples, at a
// fixed physics step (40 steps per 30 Hz control period, 1.2 kHz):
//   reference profile → impedance controller → servo motor + 0.5 m arm ⇄ rope chain ⇄ human hand
// and observes the human through a ZED2-like body tracker. Commands are held for the control
// period; the rope's torque enters the motor, so the controller's torque estimate, and hence
// the actions, depend on what the human does.
// Every number follows from the seed: trajectory j of split s of condition c draws from
// Rng(seed).split((c << 32) | (s << 24) | j) (its random stance from that stream's own
// split(kStanceStream)), so trajectories are simulated in parallel and
// are identical whatever the thread count, and adding trajectories or steps leaves the existing
// ones (and their prefixes) unchanged. Functions here are thread-safe (no shared state).
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "phri/body_tracker.h"
#include "phri/dataset.h"
#include "phri/human_partner.h"
#include "phri/impedance_controller.h"
#include "phri/rng.h"
#include "phri/rope_chain.h"
#include "phri/servo_motor.h"
#include "phri/skeleton.h"
#include "phri/status.h"
#include "phri/velocity_profile.h"

namespace phri {

enum class RopeMotion { kRotation, kSwinging };
enum class RopeSpeed { kSlow, kFast };

// One of the 8 conditions (motion × speed × arm). Index = 4·motion + 2·speed + arm, with
// rotation, slow, left first.
struct RopeCondition {
  RopeMotion motion = RopeMotion::kRotation;
  RopeSpeed speed = RopeSpeed::kSlow;
  Arm arm = Arm::kLeft;

  static constexpr int kCount = 8;
  static RopeCondition from_index(int index);
  int index() const;
  // {"motion": rotation|swinging, "arm": left|right, "speed": slow|fast}
  std::map<std::string, std::string> labels() const;
  // "rotation/slow/left"
  std::string name() const;
  // The robot's reference (Table param_motion): trapezoid v ∈ {0.8, 1.2} turns/s for rotation,
  // cosine v ∈ {0.5, 1.0} turns/s with t_s = 0.6π s for swinging.
  VelocityProfile profile() const;
};

// Where the human stands across the robot's plane: the lateral (y) position of the pelvis.
enum class RopeStance {
  kRandom,    // uniform in ±0.2 m, independent of the arm
  kArm,       // off to the side of the active hand, which is then roughly in line with the robot
  kCentered,  // 0
};

// "random", "arm" or "centered".
const char* stance_name(RopeStance stance);
// The stance of that name; InvalidArgument naming the field "stance" for any other text.
Result<RopeStance> parse_stance(const std::string& name);

// The stream id, within a trial's Rng, that a random stance draws from (so that the stance
// shifts none of the trial's other draws).
constexpr uint64_t kStanceStream = 0;

// Everything that defines one trial; sample_rope_trial draws the per-trial variation.
struct RopeTrial {
  RopeCondition condition;
  double dt = 1.0 / 30.0;  // control and camera period (s)
  int substeps = 40;       // physics steps per control period
  double settle = 1.5;     // s of physics with the robot holding still before recording
  Eigen::Vector3d joint = Eigen::Vector3d(1.8, 0.0, 1.25);  // robot joint, world (m)
  ServoParams servo;
  ImpedanceParams controller;
  RopeParams rope;
  BodyShape body;
  HandParams hand;
  TrackerParams tracker;
  double sway = 1.0;                       // how much the torso follows the hand
  double encoder_resolution = 1.0 / 8192;  // turns
  double velocity_noise = 0.003;           // turns/s
  double current_noise = 0.2;              // A
  double action_resolution = 1e-6;         // recorded actions are multiples of this
};

// Draws a trial of the condition: body height 1.60-1.90 m, stance and heading, reaction delay
// 0.12-0.25 s, anticipation, tempo ±10 %, hand gain 0.3-0.45 of the arm, arm compliance,
// hand wander, rope slack and mass, camera noise, outlier and drop-out rates. The draws from
// rng are the same whatever the stance (a random lateral position comes from
// rng.split(kStanceStream)), so `arm` gives the trials of earlier versions bit for bit.
RopeTrial sample_rope_trial(const RopeCondition& condition, Rng& rng,
                            RopeStance stance = RopeStance::kRandom);

// One simulated trial: the dataset's rows plus the hidden quantities behind them.
struct RopeTrialRecord {
  MatrixD obs;              // [T, 60]
  MatrixD act;              // [T, 3]: Δθ_cmd (turns), Δθ̇_cmd (turns/s), Δτ_cmd (N·m)
  VectorD robot_angle;      // θ measured at each control step (turns)
  VectorD robot_velocity;   // θ̇ measured (turns/s)
  VectorD external_torque;  // the controller's τ (N·m)
  VectorD rope_torque;      // true torque of the rope about the joint (N·m)
  VectorD rope_tension;     // true tension at the arm tip (N)
  MatrixD hand;             // [T, 3] true position of the human's grip (m)
};

// Simulates `steps` control steps (≥ 1). Internal error, naming the step, if the physics
// produced a non-finite or runaway state.
Result<RopeTrialRecord> simulate_rope_trial(const RopeTrial& trial, int steps, Rng& rng);

struct SimulationOptions {
  uint64_t seed = 1;
  int train = 11, val = 3, test = 3;  // trajectories per condition
  int steps = 900;
  RopeStance stance = RopeStance::kRandom;
  std::string name = "rope";
};

// Per trajectory, what `phri simulate` summarizes.
struct RopeTrajectoryStats {
  int condition = 0;
  double robot_speed = 0;      // mean |θ̇| (turns/s)
  double rope_tension = 0;     // mean tension at the arm tip (N)
  double wrist_amplitude = 0;  // active wrist: RMS distance from its mean in the y-z plane (m)
  double wrist_period = 0;     // active wrist: period of the strongest y-z spectral peak (s)
};

struct RopeSimulation {
  Dataset dataset;
  std::vector<RopeTrajectoryStats> stats;  // one per trajectory, dataset order
};

// Validates options (InvalidArgument naming the field: train ≥ 1, val ≥ 0, test ≥ 0, each at
// most 10000, steps in [2, 100000], at most 2,000,000 rows in all) and simulates 8 conditions ×
// (train+val+test) trajectories with TBB, in condition order (see RopeCondition), within a
// condition train, then val, then test; files traj_000.csv, traj_001.csv, ...; normalization
// computed. progress(done, total), if given, is called after each trajectory, one call at a
// time, from worker threads.
Result<RopeSimulation> simulate_rope(const SimulationOptions& options,
                                     const std::function<void(int, int)>& progress = {});

// The same, the dataset only.
Result<Dataset> simulate_rope_dataset(const SimulationOptions& options);

struct WristStats {
  double amplitude = 0;  // m
  double period = 0;     // s; 0 when no peak between 0.2 and 5 Hz
};

// Active-wrist statistics from raw observations (columns of docs/formats.md#dataset-folder), over
// at most the first 1800 steps: the wrist's y and z, mean removed; their RMS radius; and the period
// of the peak of the summed y and z power spectra between 0.2 and 5 Hz (Hann window, 4× zero-padded
// scan), doubled when the path's autocorrelation shows that peak is the second harmonic of a wide
// swing.
WristStats active_wrist_stats(const MatrixD& obs, Arm arm, double dt);

struct ConditionSummary {
  std::string condition;  // RopeCondition::name()
  int trajectories = 0;
  double robot_speed = 0, rope_tension = 0, wrist_amplitude = 0, wrist_period = 0;  // means
};

// Means of the per-trajectory statistics over each condition present, in condition order.
std::vector<ConditionSummary> summarize_conditions(const RopeSimulation& simulation);

}  // namespace phri
