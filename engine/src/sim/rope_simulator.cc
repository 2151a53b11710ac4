#include "phri/rope_simulator.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <mutex>

namespace phri {
namespace {

double side_of(Arm arm) {
  return arm == Arm::kLeft ? 1.0 : -1.0;
}

// The torso, head and passive arm follow the active hand; lean is smoothed over ~0.15 s.
class BodyResponse {
 public:
  explicit BodyResponse(const RopeTrial& trial) : trial_(trial) {}

  BodyMotion update(const HumanPartner& human, const Eigen::Vector3d& rope_force,
                    const Eigen::Vector3d& robot_tip) {
    const Eigen::Vector3d d = human.hand() - trial_.hand.centre;
    const double s = trial_.sway;
    // The body sways with the hand and is pulled towards the robot by the rope.
    const Eigen::Vector3d lean_target =
        s * Eigen::Vector3d(0.25 * d.x(), 0.15 * d.y(), 0.06 * d.z()) + 0.002 * s * rope_force;
    lean_ += (lean_target - lean_) * (trial_.dt / (0.15 + trial_.dt));
    BodyMotion m;
    m.lean = lean_;
    m.torso_yaw = 0.4 * s * d.y();
    const Eigen::Vector3d head = trial_.body.rest_shoulder(trial_.condition.arm);
    const double gaze = std::atan2(robot_tip.y() - head.y(), robot_tip.x() - head.x());
    m.head_yaw = 0.3 * (gaze - trial_.body.heading);
    m.head_pitch = 0.15 - 0.2 * d.z();
    m.active_grip = human.hand();
    m.passive_wrist = -0.25 * s * d + 0.5 * lean_;
    return m;
  }

 private:
  const RopeTrial& trial_;
  Eigen::Vector3d lean_ = Eigen::Vector3d::Zero();
};

// The pelvis's lateral position (m). Two draws from rng whatever the stance, so that the
// trial's later draws do not depend on it; a random stance draws from its own stream.
double lateral_stance(RopeStance stance, double side, double height, Rng& rng) {
  // `arm`: the active hand roughly in line with the robot's axis.
  const double reach = rng.uniform(0.4, 0.9);
  const double jitter = rng.uniform(-0.05, 0.05);
  switch (stance) {
    case RopeStance::kArm:
      return -side * 0.129 * height * reach + jitter;
    case RopeStance::kCentered:
      return 0.0;
    case RopeStance::kRandom:
      break;
  }
  return rng.split(kStanceStream).uniform(-0.2, 0.2);
}

bool runaway(const Eigen::Vector3d& p) {
  return !p.allFinite() || p.cwiseAbs().maxCoeff() > 20.0;
}

Status validate(const SimulationOptions& o) {
  auto count = [](const char* field, int n, int min) -> Status {
    if (n < min || n > 10000) {
      return Status::InvalidArgument(std::string(field) + " must be in [" + std::to_string(min) +
                                     ", 10000] trajectories per condition, got " +
                                     std::to_string(n));
    }
    return Status::Ok();
  };
  if (Status s = count("train", o.train, 1); !s.ok()) return s;
  if (Status s = count("val", o.val, 0); !s.ok()) return s;
  if (Status s = count("test", o.test, 0); !s.ok()) return s;
  if (o.steps < 2 || o.steps > 100000) {
    return Status::InvalidArgument("steps must be in [2, 100000], got " + std::to_string(o.steps));
  }
  const int64_t rows = int64_t{RopeCondition::kCount} * (o.train + o.val + o.test) * o.steps;
  if (rows > 2000000) {
    return Status::InvalidArgument("steps: 8 conditions × " +
                                   std::to_string(o.train + o.val + o.test) + " trajectories × " +
                                   std::to_string(o.steps) + " steps = " + std::to_string(rows) +
                                   " rows, more than the limit of 2000000");
  }
  return Status::Ok();
}

}  // namespace

// --- conditions ---------------------------------------------------------------------------

RopeCondition RopeCondition::from_index(int index) {
  RopeCondition c;
  c.motion = (index >> 2) & 1 ? RopeMotion::kSwinging : RopeMotion::kRotation;
  c.speed = (index >> 1) & 1 ? RopeSpeed::kFast : RopeSpeed::kSlow;
  c.arm = index & 1 ? Arm::kRight : Arm::kLeft;
  return c;
}

int RopeCondition::index() const {
  return 4 * (motion == RopeMotion::kSwinging) + 2 * (speed == RopeSpeed::kFast) +
         (arm == Arm::kRight);
}

std::map<std::string, std::string> RopeCondition::labels() const {
  return {{"motion", motion == RopeMotion::kRotation ? "rotation" : "swinging"},
          {"arm", arm == Arm::kLeft ? "left" : "right"},
          {"speed", speed == RopeSpeed::kSlow ? "slow" : "fast"}};
}

std::string RopeCondition::name() const {
  const auto l = labels();
  return l.at("motion") + "/" + l.at("speed") + "/" + l.at("arm");
}

VelocityProfile RopeCondition::profile() const {
  const bool fast = speed == RopeSpeed::kFast;
  if (motion == RopeMotion::kRotation) return VelocityProfile::Trapezoid(fast ? 1.2 : 0.8);
  return VelocityProfile::Cosine(fast ? 1.0 : 0.5);
}

// --- stance -------------------------------------------------------------------------------

const char* stance_name(RopeStance stance) {
  switch (stance) {
    case RopeStance::kArm:
      return "arm";
    case RopeStance::kCentered:
      return "centered";
    case RopeStance::kRandom:
      break;
  }
  return "random";
}

Result<RopeStance> parse_stance(const std::string& name) {
  for (RopeStance s : {RopeStance::kRandom, RopeStance::kArm, RopeStance::kCentered}) {
    if (name == stance_name(s)) return s;
  }
  return Status::InvalidArgument("stance must be random, arm or centered, not \"" + name + "\"")
      .with_field("stance");
}

// --- one trial ----------------------------------------------------------------------------

RopeTrial sample_rope_trial(const RopeCondition& condition, Rng& rng, RopeStance stance) {
  RopeTrial t;
  t.condition = condition;
  const double side = side_of(condition.arm);
  BodyShape& b = t.body;
  b.height = rng.uniform(1.60, 1.90);
  b.heading = rng.uniform(-0.14, 0.14);
  const double stance_y = lateral_stance(stance, side, b.height, rng);
  b.stance = Eigen::Vector2d(rng.uniform(-0.12, 0.12), stance_y);
  const Eigen::Vector3d f(std::cos(b.heading), std::sin(b.heading), 0.0);
  const Eigen::Vector3d l(-std::sin(b.heading), std::cos(b.heading), 0.0);

  HandParams& h = t.hand;
  h.centre = b.rest_shoulder(condition.arm) +
             b.height * (0.17 * f - side * 0.03 * l + Eigen::Vector3d(0, 0, -0.14));
  h.radius = rng.uniform(0.3, 0.45) * t.servo.arm_length;
  h.reaction_delay = rng.uniform(0.12, 0.25);
  h.anticipation = h.reaction_delay * rng.uniform(0.4, 0.9);
  h.tempo = rng.uniform(0.9, 1.1);
  h.tracking_hz = rng.uniform(1.5, 3.0);
  h.tracking_damping = rng.uniform(0.6, 0.9);
  h.mass = rng.uniform(0.8, 1.2);
  h.stiffness = rng.uniform(150.0, 400.0);
  h.damping = 2.0 * rng.uniform(0.6, 1.0) * std::sqrt(h.stiffness * h.mass);
  h.noise = rng.uniform(0.004, 0.015);
  h.noise_time = rng.uniform(0.3, 1.0);

  const double span = (t.joint - h.centre).norm();
  t.rope.length = span + rng.uniform(0.45, 0.7);
  t.rope.mass = rng.uniform(0.25, 0.4);

  TrackerParams& c = t.tracker;
  c.noise *= rng.uniform(0.7, 1.3);
  c.outlier_rate = rng.uniform(0.0005, 0.002);
  c.dropout_rate = rng.uniform(0.0005, 0.0015);
  c.body_dropout_rate = rng.uniform(0.0005, 0.002);
  t.sway = rng.uniform(0.6, 1.4);
  return t;
}

Result<RopeTrialRecord> simulate_rope_trial(const RopeTrial& trial, int steps, Rng& rng) {
  const double dt = trial.dt, h = dt / trial.substeps;
  ServoMotor motor(trial.servo, trial.joint);
  HumanPartner human(trial.hand, h, 0.0);
  RopeChain rope(trial.rope, motor.tip(), human.hand());
  BodyTracker tracker(trial.tracker, dt);
  BodyResponse body(trial);
  ImpedanceParams cp = trial.controller;
  cp.dt = dt;
  ImpedanceController controller(cp);
  ReferenceGenerator reference(trial.condition.profile(), dt);

  auto physics = [&](const MotorCommand& cmd) {
    for (int s = 0; s < trial.substeps; ++s) {
      rope.step(motor.tip(), human.hand(), h);
      motor.step(cmd, rope.force_on_robot().dot(motor.tip_tangent()), h);
      human.step(motor.angle(), rope.force_on_human());
    }
  };
  const MotorCommand hold;  // θ_cmd = θ̇_cmd = τ_cmd = 0: the robot at rest before the trial
  const int settle_steps = static_cast<int>(std::round(trial.settle / dt));
  for (int n = 0; n < settle_steps; ++n) physics(hold);

  RopeTrialRecord r;
  r.obs.resize(steps, kObservationDim);
  r.act.resize(steps, 3);
  r.robot_angle.resize(steps);
  r.robot_velocity.resize(steps);
  r.external_torque.resize(steps);
  r.rope_torque.resize(steps);
  r.rope_tension.resize(steps);
  r.hand.resize(steps, 3);
  MotorCommand previous = hold;
  for (int n = 0; n < steps; ++n) {
    // Sensors: quantized encoder, noisy velocity estimate and current.
    const double angle =
        std::round(motor.angle() / trial.encoder_resolution) * trial.encoder_resolution;
    const double velocity = motor.velocity() + trial.velocity_noise * rng.normal();
    const double current = motor.filtered_torque() / cp.kappa + trial.current_noise * rng.normal();
    const ReferenceGenerator::Sample ref = reference.next();
    const MotorCommand cmd = controller.step(angle, velocity, current, ref.angle, ref.velocity);
    const double scale = std::round(1.0 / trial.action_resolution);
    r.act(n, 0) = std::round((cmd.angle - previous.angle) * scale) / scale;
    r.act(n, 1) = std::round((cmd.velocity - previous.velocity) * scale) / scale;
    r.act(n, 2) = std::round((cmd.torque - previous.torque) * scale) / scale;
    previous = cmd;

    const BodyMotion motion = body.update(human, rope.force_on_human(), motor.tip());
    tracker.observe(body_keypoints(trial.body, trial.condition.arm, motion), rng,
                    r.obs.row(n).data());
    r.robot_angle[n] = angle;
    r.robot_velocity[n] = velocity;
    r.external_torque[n] = controller.external_torque();
    r.rope_torque[n] = rope.force_on_robot().dot(motor.tip_tangent());
    r.rope_tension[n] = rope.robot_tension();
    r.hand.row(n) = human.hand().transpose();

    human.update_wander(dt, rng);
    physics(cmd);
    bool bad =
        runaway(human.hand()) || !std::isfinite(motor.angle()) || std::abs(motor.velocity()) > 50.0;
    for (const auto& p : rope.positions()) bad = bad || runaway(p);
    if (bad || !r.obs.row(n).allFinite() || !r.act.row(n).allFinite()) {
      return Status::Internal("rope simulation diverged at step " + std::to_string(n) + " (" +
                              trial.condition.name() + ")");
    }
  }
  return r;
}

// --- statistics ---------------------------------------------------------------------------

namespace {

// |Y(f)|² + |Z(f)|² of the two columns of yz at frequency f (Hz), samples dt apart.
double yz_power(const Eigen::MatrixXd& yz, double f, double dt) {
  const double w = 2.0 * M_PI * f * dt;
  const double cw = std::cos(w), sw = std::sin(w);
  double c = 1, s = 0, ry = 0, iy = 0, rz = 0, iz = 0;
  for (Index t = 0; t < yz.rows(); ++t) {  // rotating phasor instead of a sin/cos per sample
    ry += yz(t, 0) * c;
    iy += yz(t, 0) * s;
    rz += yz(t, 1) * c;
    iz += yz(t, 1) * s;
    const double c2 = c * cw - s * sw;
    s = s * cw + c * sw;
    c = c2;
  }
  return ry * ry + iy * iy + rz * rz + iz * iz;
}

// Normalized autocorrelation of the 2-D path yz at a lag of `lag` samples (0 when too long).
double autocorrelation(const Eigen::MatrixXd& yz, double lag) {
  const Index l = static_cast<Index>(std::lround(lag)), n = yz.rows();
  if (l <= 0 || l >= n - 1) return 0.0;
  const double c = (yz.topRows(n - l).array() * yz.bottomRows(n - l).array()).sum();
  const double v = std::sqrt(yz.topRows(n - l).squaredNorm() * yz.bottomRows(n - l).squaredNorm());
  return v > 0 ? c / v : 0.0;
}

}  // namespace

WristStats active_wrist_stats(const MatrixD& obs, Arm arm, double dt) {
  WristStats out;
  const Index n = std::min<Index>(obs.rows(), 1800);
  if (n < 4 || obs.cols() < kObservationDim) return out;
  const int k = body18::wrist(arm);
  Eigen::MatrixXd yz(n, 2);
  for (Index t = 0; t < n; ++t) yz.row(t) << obs(t, 3 * k + 1), obs(t, 3 * k + 2);
  yz.rowwise() -= yz.colwise().mean();
  out.amplitude = std::sqrt(yz.rowwise().squaredNorm().mean());
  Eigen::MatrixXd windowed = yz;
  for (Index t = 0; t < n; ++t) {
    windowed.row(t) *= 0.5 - 0.5 * std::cos(2.0 * M_PI * static_cast<double>(t) / (n - 1));
  }
  const double df = 1.0 / (4.0 * n * dt);  // 4× zero-padded grid
  double best = 0, best_f = 0;
  for (double f = 0.2; f <= 5.0; f += df) {
    const double p = yz_power(windowed, f, dt);
    if (p > best) best = p, best_f = f;
  }
  if (best_f == 0) return out;
  // A wide swing puts much of the vertical motion at twice its frequency. The path repeats
  // only after the full period, so prefer twice the peak's period when the motion correlates
  // clearly better with itself after that lag.
  out.period = 1.0 / best_f;
  if (autocorrelation(yz, 2.0 * out.period / dt) > autocorrelation(yz, out.period / dt) + 0.2) {
    out.period *= 2.0;
  }
  return out;
}

Result<RopeSimulation> simulate_rope(const SimulationOptions& options,
                                     const std::function<void(int, int)>& progress) {
  if (Status s = validate(options); !s.ok()) return s;
  const int per = options.train + options.val + options.test;
  const int total = RopeCondition::kCount * per;
  RopeSimulation sim;
  Dataset& ds = sim.dataset;
  ds.name = options.name;
  ds.dt = 1.0 / 30.0;
  ds.obs_dim = kObservationDim;
  ds.act_dim = 3;
  ds.trajectories.resize(total);
  sim.stats.resize(total);
  std::vector<Status> errors(total);
  std::atomic<int> done{0};
  std::mutex progress_mutex;
  const Rng root(options.seed);

  tbb::parallel_for(0, total, [&](int i) {
    const int c = i / per, j = i % per;
    const int split = j < options.train ? 0 : (j < options.train + options.val ? 1 : 2);
    const int within =
        j - (split == 0 ? 0 : (split == 1 ? options.train : options.train + options.val));
    Rng rng = root.split((uint64_t(c) << 32) | (uint64_t(split) << 24) | uint64_t(within));
    const RopeCondition cond = RopeCondition::from_index(c);
    const RopeTrial trial = sample_rope_trial(cond, rng, options.stance);
    auto rec = simulate_rope_trial(trial, options.steps, rng);
    if (!rec.ok()) {
      errors[i] = rec.status();
    } else {
      Trajectory& t = ds.trajectories[i];
      char file[32];
      std::snprintf(file, sizeof file, "traj_%03d.csv", i);
      t.file = file;
      t.split = split == 0 ? "train" : (split == 1 ? "val" : "test");
      t.labels = cond.labels();
      t.obs = std::move(rec->obs);
      t.act = std::move(rec->act);
      RopeTrajectoryStats& st = sim.stats[i];
      st.condition = c;
      st.robot_speed = rec->robot_velocity.cwiseAbs().mean();
      st.rope_tension = rec->rope_tension.mean();
      const WristStats w = active_wrist_stats(t.obs, cond.arm, ds.dt);
      st.wrist_amplitude = w.amplitude;
      st.wrist_period = w.period;
    }
    const int finished = ++done;
    if (progress) {
      std::lock_guard<std::mutex> lock(progress_mutex);
      progress(finished, total);
    }
  });
  for (const Status& s : errors) {
    if (!s.ok()) return s;
  }
  auto norm = compute_normalization(ds);
  if (!norm.ok()) return norm.status();
  ds.normalization = std::move(*norm);
  return sim;
}

Result<Dataset> simulate_rope_dataset(const SimulationOptions& options) {
  auto sim = simulate_rope(options);
  if (!sim.ok()) return sim.status();
  return std::move(sim->dataset);
}

std::vector<ConditionSummary> summarize_conditions(const RopeSimulation& simulation) {
  std::vector<ConditionSummary> rows(RopeCondition::kCount);
  for (int c = 0; c < RopeCondition::kCount; ++c)
    rows[c].condition = RopeCondition::from_index(c).name();
  for (const RopeTrajectoryStats& s : simulation.stats) {
    ConditionSummary& r = rows[s.condition];
    ++r.trajectories;
    r.robot_speed += s.robot_speed;
    r.rope_tension += s.rope_tension;
    r.wrist_amplitude += s.wrist_amplitude;
    r.wrist_period += s.wrist_period;
  }
  std::vector<ConditionSummary> out;
  for (ConditionSummary& r : rows) {
    if (r.trajectories == 0) continue;
    const double n = r.trajectories;
    r.robot_speed /= n;
    r.rope_tension /= n;
    r.wrist_amplitude /= n;
    r.wrist_period /= n;
    out.push_back(r);
  }
  return out;
}

}  // namespace phri
