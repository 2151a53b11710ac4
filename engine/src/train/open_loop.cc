#include "phri/open_loop.h"

#include <limits>

namespace phri {
namespace {

double row_squared_error(const Eigen::Ref<const MatrixF>& pred, const MatrixF& target, Index b) {
  double sum = 0;
  for (Index k = 0; k < target.cols(); ++k) {
    const double e = static_cast<double>(pred(b, k)) - static_cast<double>(target(b, k));
    sum += e * e;
  }
  return sum;
}

}  // namespace

bool is_open_loop_start(int t, int steps, const OpenLoopOptions& options) {
  return options.stride > 0 && t > 0 && t % options.stride == 0 && t + options.horizon <= steps - 1;
}

double at_horizon(const std::vector<double>& curve, int k) {
  return k >= 1 && static_cast<size_t>(k) <= curve.size()
             ? curve[k - 1]
             : std::numeric_limits<double>::quiet_NaN();
}

std::vector<double> HorizonErrors::mse() const {
  if (count_.empty() || count_[0] == 0) return {};
  std::vector<double> out(sum_.size());
  for (size_t k = 0; k < sum_.size(); ++k) {
    out[k] = count_[k] > 0 ? sum_[k] / static_cast<double>(count_[k])
                           : std::numeric_limits<double>::quiet_NaN();
  }
  return out;
}

void run_open_loop(
    PhriModel<float>& model, OpenLoopKind kind, const MatrixF& next_state,
    const std::vector<MatrixF>& act,
    const std::function<void(int k, const Eigen::Ref<const MatrixF>& pred)>& on_prediction,
    MatrixF& state) {
  const bool dynamics = kind == OpenLoopKind::kDynamics;
  if (dynamics) state = next_state;
  for (size_t j = 1; j <= act.size(); ++j) {
    model.forward_open_loop(act[j - 1], dynamics ? &state : nullptr);
    on_prediction(static_cast<int>(j) + 1, model.observation_pred());
    if (dynamics) state = model.next_state();
    model.advance();
  }
}

Result<MatrixF> predict_open_loop(PhriModel<float>& model, const MatrixF& obs, const MatrixF& act,
                                  int t0, int horizon, OpenLoopKind kind) {
  const ModelShape& shape = model.shape();
  if (obs.cols() != shape.obs_dim || act.cols() != shape.act_dim || act.rows() != obs.rows()) {
    return Status::InvalidArgument("the trajectory's dimensions do not fit the model");
  }
  const Index steps = obs.rows();
  if (t0 < 0 || horizon < 1 || t0 + horizon > steps - 1) {
    return Status::InvalidArgument("the start must satisfy 0 <= start and start + " +
                                   std::to_string(horizon) + " <= " + std::to_string(steps - 1))
        .with_field("start");
  }
  MatrixF pred(horizon, shape.obs_dim), next_state;
  MatrixF o(1, shape.obs_dim), a(1, shape.act_dim);
  model.begin_batch(1);
  for (int t = 0; t <= t0; ++t) {
    o = obs.row(t);
    a = act.row(t);
    model.forward_means(o, a);
    model.advance();
  }
  pred.row(0) = model.observation_pred().row(0);
  next_state = model.next_state();
  std::vector<MatrixF> ahead(horizon - 1);
  for (int j = 1; j < horizon; ++j) ahead[j - 1] = act.row(t0 + j);
  MatrixF state;
  run_open_loop(
      model, kind, next_state, ahead,
      [&](int k, const Eigen::Ref<const MatrixF>& p) { pred.row(k - 1) = p.row(0); }, state);
  return pred;
}

OpenLoopEvaluator::OpenLoopEvaluator(const JobData& data, const OpenLoopOptions& options)
    : data_(data),
      options_(options),
      memory_(options.horizon),
      dynamics_(options.horizon),
      features_(options.stride >= options.horizon - 1 ? std::max(0, options.horizon - 1) : 0),
      act_(std::max(0, options.horizon - 1)),
      target_(std::max(0, options.horizon - 1)) {}

void OpenLoopEvaluator::begin_batch(const int* indices, int count) {
  ahead_.assign(data_, indices, count);
  rows_.assign(count, 0);
  features_from_ = -1;
  obs_scratch_.resize(count, data_.obs_dim());
  for (MatrixF& m : act_) m.resize(count, data_.act_dim());
  for (MatrixF& m : target_) m.resize(count, data_.obs_dim());
}

Status OpenLoopEvaluator::read_ahead(int t0) {
  for (size_t j = 1; j <= act_.size(); ++j) {
    Status s =
        ahead_.read_step(t0 + static_cast<int>(j), obs_scratch_, target_[j - 1], act_[j - 1]);
    if (!s.ok()) return s;
  }
  return Status::Ok();
}

void OpenLoopEvaluator::score(HorizonErrors& errors, int k, const Eigen::Ref<const MatrixF>& pred,
                              const MatrixF& target) {
  for (Index b = 0; b < target.rows(); ++b) {
    if (rows_[b]) errors.add(k, row_squared_error(pred, target, b), target.cols());
  }
}

Status OpenLoopEvaluator::after_step(PhriModel<float>& model, const Batch& batch, int t,
                                     const MatrixF& obs_next) {
  bool any = false;
  for (int b = 0; b < batch.size(); ++b) {
    const int steps = data_.trajectories()[batch.trajectory(b)].steps;
    rows_[b] = is_open_loop_start(t, steps, options_) ? 1 : 0;
    any = any || rows_[b];
  }
  if (!any) return Status::Ok();
  score(memory_, 1, model.observation_pred(), obs_next);
  score(dynamics_, 1, model.observation_pred(), obs_next);
  if (options_.horizon < 2) return Status::Ok();
  Status s = read_ahead(t);
  if (!s.ok()) return s;
  // Both runs in one pass: the memory-driven step, then the same step's policy, dyn and dec
  // with the dynamics-driven state. The dynamics-driven run reads neither h^s nor the priors,
  // and h^a is the same in both, so the reservoirs advance once per step (the numbers are
  // those of two separate run_open_loop calls).
  // With stride ≥ K − 1 the run keeps the feat_a of its steps for the closed loop and leaves
  // h^a at its end (has_action_features).
  const bool keep = !features_.empty();
  state_ = model.next_state();
  if (keep) {
    model.save_state_memory(saved_s_);
  } else {
    model.save_memory(saved_s_, saved_a_);
  }
  for (size_t j = 1; j <= act_.size(); ++j) {
    const int k = static_cast<int>(j) + 1;
    model.forward_open_loop(act_[j - 1], nullptr);
    if (keep) features_[j - 1] = model.action_features();
    score(memory_, k, model.observation_pred(), target_[j - 1]);
    model.forward_joint_with_state(state_);
    score(dynamics_, k, model.observation_pred(), target_[j - 1]);
    state_ = model.next_state();
    model.advance();
  }
  if (keep) {
    model.restore_state_memory(saved_s_);
    features_from_ = t;
  } else {
    model.restore_memory(saved_s_, saved_a_);
  }
  return Status::Ok();
}

}  // namespace phri
