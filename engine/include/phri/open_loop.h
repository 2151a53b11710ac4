// Open-loop prediction (docs/metrics.md, "Open-loop error"): from a start t0 the model is run
// as usual up to and including step t0, then for K − 1 more steps without reading any
// observation. Two ways to get the state s_t of those steps:
//   memory    the mean of prior_s(feat_s(h^s_{t-1})): the reservoirs' memory of the motion
//   dynamics  s_{t+1} = dyn(s_t, ã_t) of the step before, fed back
// ã_t is the policy mean (+D) or the ones vector (−D); the reservoirs advance with the s_t used
// and the true a_t, which the robot knows. ô_{t0+k} for k = 1 … K is scored against o_{t0+k};
// k = 1 is the one-step prediction of step t0.
#pragma once

#include <functional>
#include <vector>

#include "phri/batch.h"
#include "phri/job_data.h"
#include "phri/phri_model.h"
#include "phri/status.h"
#include "phri/tensor.h"

namespace phri {

enum class OpenLoopKind { kMemory, kDynamics };

struct OpenLoopOptions {
  int horizon = 30;  // K: one second at 30 Hz
  int stride = 30;   // starts t0 = stride, 2·stride, …
};

// True when t is a start of a trajectory of `steps` steps: t = stride, 2·stride, … with
// t + horizon ≤ steps − 1.
bool is_open_loop_start(int t, int steps, const OpenLoopOptions& options);

// Squared errors pooled per horizon k = 1 … K (over starts, trajectories and dimensions).
class HorizonErrors {
 public:
  explicit HorizonErrors(int horizon = 0) : sum_(horizon, 0.0), count_(horizon, 0) {}
  void add(int k, double squared_error, long values) {
    sum_[k - 1] += squared_error;
    count_[k - 1] += values;
  }
  // MSE per k (index k − 1); empty when no start was scored.
  std::vector<double> mse() const;

 private:
  std::vector<double> sum_;
  std::vector<long> count_;
};

// curve[k − 1], or NaN when the curve is shorter than k (the horizons tables report).
double at_horizon(const std::vector<double>& curve, int k);
inline constexpr int kReportedHorizons[] = {1, 10, 30};

// The open-loop steps j = 1 … K − 1 after the closed-loop step t0 (forward with the encoder,
// then advance): act[j − 1] holds a_{t0+j} [B, dim a] and next_state the dyn output of step t0.
// Calls on_prediction(k, ô_{t0+k}) for k = 2 … K. The model's reservoirs are left advanced;
// the caller saves and restores them around the run. state is work space.
void run_open_loop(
    PhriModel<float>& model, OpenLoopKind kind, const MatrixF& next_state,
    const std::vector<MatrixF>& act,
    const std::function<void(int k, const Eigen::Ref<const MatrixF>& pred)>& on_prediction,
    MatrixF& state);

// ô_{t0+1} … ô_{t0+K} [K, dim o] of one trajectory given in normalized units (obs [T, dim o],
// act [T, dim a]); reads observation rows 0 … t0 only. InvalidArgument unless
// 0 ≤ t0, 1 ≤ K and t0 + K ≤ T − 1, or when the sizes do not fit the model.
Result<MatrixF> predict_open_loop(PhriModel<float>& model, const MatrixF& obs, const MatrixF& act,
                                  int t0, int horizon, OpenLoopKind kind);

// Both open-loop errors over the trajectories of an evaluation pass. Use: begin_batch(batch)
// for each batch, then after_step(t) after every closed-loop step of it.
class OpenLoopEvaluator {
 public:
  OpenLoopEvaluator(const JobData& data, const OpenLoopOptions& options);

  // A new batch of the evaluation: the data's trajectories indices[0 … count), as the
  // closed-loop Batch was assigned; their steps are read ahead by a second reader, so the
  // closed-loop pass keeps its own window.
  void begin_batch(const int* indices, int count);
  // After closed-loop step t of the batch (model.forward at t without noise, then
  // model.advance()): at a start, scores k = 1 from step t's prediction (obs_next = o_{t+1})
  // and runs both rollouts for the rows that have K more steps, leaving the reservoirs as they
  // were. IoError when the data cannot be read.
  Status after_step(PhriModel<float>& model, const Batch& batch, int t, const MatrixF& obs_next);

  // Whether closed-loop step t of the batch may take feat_a from the last open-loop run
  // (PhriModel::forward_with_action_features with action_features(t), then advance_state()):
  // t0 < t < t0 + K for that run's start t0. Runs leave h^a at their end, which the closed loop
  // would reach at t0 + K − 1 anyway, when the next start comes no earlier (stride ≥ K − 1);
  // otherwise they set h^a back and this is always false.
  bool has_action_features(int t) const {
    return features_from_ >= 0 && t > features_from_ &&
           t - features_from_ <= static_cast<int>(features_.size());
  }
  const MatrixF& action_features(int t) const { return features_[t - features_from_ - 1]; }

  std::vector<double> memory_mse() const { return memory_.mse(); }
  std::vector<double> dynamics_mse() const { return dynamics_.mse(); }

 private:
  Status read_ahead(int t0);
  void score(HorizonErrors& errors, int k, const Eigen::Ref<const MatrixF>& pred,
             const MatrixF& target);

  const JobData& data_;
  OpenLoopOptions options_;
  Batch ahead_;
  std::vector<char> rows_;  // rows scored at the current start
  HorizonErrors memory_, dynamics_;
  // feat_a of the last run's steps t0 + j, j = 1 … K − 1 (features_[j − 1]); features_from_
  // is that run's t0 (−1: none yet in this batch).
  std::vector<MatrixF> features_;
  int features_from_ = -1;
  // Work space: a_{t0+j}, o_{t0+j+1} for j = 1 … K − 1, saved reservoirs, states.
  std::vector<MatrixF> act_, target_;
  MatrixF obs_scratch_, state_;
  ReservoirState saved_s_, saved_a_;
};

}  // namespace phri
