#include "phri/trainer.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <set>
#include <sstream>
#include <tuple>

#include "phri/batch.h"
#include "phri/checkpoint.h"
#include "phri/csv_text.h"
#include "phri/open_loop.h"
#include "phri/phri_model.h"
#include "phri/resume_state.h"
#include "phri/td_amsgrad.h"

namespace phri {
namespace {

// Rng streams of one job (Rng::split of the job seed): each use draws from its own stream, so
// no use shifts another's numbers. Streams 1-3 initialize the model (job_model).
enum Stream : uint64_t { kShuffleStream = 4, kNoiseStream = 5 };

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string at_step(int epoch, long step) {
  return "epoch " + std::to_string(epoch) + ", step " + std::to_string(step);
}

Status check_job(const JobData& d, const TrainConfig& config) {
  Status s = validate_config(config);
  if (!s.ok()) return s;
  long train_steps = 0;
  for (int i : split_indices(d, "train")) {
    train_steps += std::max(0, d.trajectories()[i].steps - 1);
  }
  if (train_steps == 0) {
    return Status::InvalidArgument("the dataset has no training trajectory of 2 or more steps");
  }
  return Status::Ok();
}

nlohmann::json normalization_json(const Normalization& n) {
  auto vec = [](const VectorD& v) { return std::vector<double>(v.data(), v.data() + v.size()); };
  return {{"obs_mean", vec(n.obs_mean)},
          {"obs_std", vec(n.obs_std)},
          {"act_mean", vec(n.act_mean)},
          {"act_std", vec(n.act_std)}};
}

// Pooled squared errors of one split, in double (docs/metrics.md).
struct ErrorSums {
  double obs = 0, action = 0, policy = 0;
  long obs_count = 0, act_count = 0;

  SplitMetrics metrics() const {
    SplitMetrics m;
    m.obs_mse = obs_count > 0 ? obs / static_cast<double>(obs_count) : kNaN;
    m.action_mse = act_count > 0 ? action / static_cast<double>(act_count) : kNaN;
    m.policy_mse = act_count > 0 ? policy / static_cast<double>(act_count) : kNaN;
    return m;
  }
};

double squared_error(const Eigen::Ref<const MatrixF>& pred, const MatrixF& target, Index row) {
  double sum = 0;
  for (Index k = 0; k < target.cols(); ++k) {
    const double e = static_cast<double>(pred(row, k)) - static_cast<double>(target(row, k));
    sum += e * e;
  }
  return sum;
}

// One job: the model, its optimizers and every buffer of the step loop.
class TrainingJob {
 public:
  TrainingJob(const JobData& data, const TrainConfig& config, const Flags& flags, uint64_t seed,
              const TrainHooks& hooks)
      : data_(data),
        config_(config),
        flags_(flags),
        seed_(seed),
        hooks_(hooks),
        shuffle_rng_(Rng(seed).split(kShuffleStream)),
        noise_rng_(Rng(seed).split(kNoiseStream)),
        model_(job_model<float>(model_shape(config, data.obs_dim(), data.act_dim()), flags, seed)) {
    model_.set_parallel(hooks.threads > 1);
    OptimizerOptions options;
    options.kind = config.optimizer == "adam" ? OptimizerOptions::Kind::kAdam
                                              : OptimizerOptions::Kind::kTdAmsGrad;
    options.lr = config.lr;
    options.beta1 = config.opt_beta1;
    options.beta2 = config.opt_beta2;
    options.eps = config.opt_eps;
    options.k_dof = config.opt_k_dof;
    options.decay = config.opt_decay;
    // One optimizer per module: each tensor's update is independent, so modules step in
    // any order and on any thread without changing a number.
    for (int m = 0; m < kNumModules; ++m) {
      optimizers_.emplace_back(model_.module_parameters(m), options);
    }
    // A module's optimizer steps as soon as backward() has its gradients, while they are in
    // cache; each tensor's update depends on nothing else, so no number changes.
    model_.set_on_gradients_done([this](int m) { optimizers_[m].step_and_zero_grad(); });
    train_ = split_indices(data, "train");
  }

  // The model's gradient callback holds this job's address.
  TrainingJob(const TrainingJob&) = delete;
  TrainingJob& operator=(const TrainingJob&) = delete;

  Result<TrainOutcome> run();

 private:
  nlohmann::json identity() const;
  std::string state_path() const {
    return (std::filesystem::path(hooks_.state_dir) / kResumeStateFile).string();
  }
  Status resume(TrainOutcome& outcome);
  Status save_state(const TrainOutcome& outcome, int epoch);
  Status train_epoch(int epoch, EpochRecord& record);
  Status train_batch(int epoch, long steps_per_epoch, long& step, double& loss_sum);
  void size_buffers(Index batch);
  void draw_noise();
  // The split's metrics, with the open-loop errors when open_loop is set; latents, when given,
  // get μ_q along every trajectory; loss, when given, gets the validation objective (the
  // training loss with zero noise, per trajectory step).
  Result<SplitMetrics> evaluate(const std::vector<int>& indices,
                                std::vector<LatentTrajectory>* latents, bool open_loop = true,
                                double* loss = nullptr);
  Status write_checkpoint(const std::string& path, int epoch);
  // After the last checkpoint: the best epoch's test metrics and checkpoint.
  Status finish_best(TrainOutcome& outcome);

  const JobData& data_;
  const TrainConfig& config_;
  const Flags flags_;
  const uint64_t seed_;
  const TrainHooks& hooks_;
  Rng shuffle_rng_, noise_rng_;
  PhriModel<float> model_;
  std::vector<TdAmsGrad<float>> optimizers_;
  std::vector<int> train_;
  std::vector<NamedTensor> best_parameters_;  // of best_epoch(epochs so far)

  // Step buffers, sized per batch size.
  Batch batch_;
  MatrixF obs_, obs_next_, act_;
  VectorF weight_;
  StepNoise<float> noise_;
};

nlohmann::json TrainingJob::identity() const {
  nlohmann::json config = to_json(config_);
  config.erase("epochs");  // a job may be resumed to train for more epochs
  // The validation's cadence changes what is measured, never what is trained.
  config.erase("val_open_loop_every");
  // Once, at the top level, as before state_dim was a config key: states saved then still match.
  config.erase("state_dim");
  // The reservoir knobs only when they differ from the defaults, so that states saved before
  // they were config keys still match.
  const TrainConfig defaults;
  for (const auto& [key, value, standard] :
       {std::tuple{"rc_radius", config_.rc_radius, defaults.rc_radius},
        std::tuple{"rc_leak", config_.rc_leak, defaults.rc_leak},
        std::tuple{"rc_phase", config_.rc_phase, defaults.rc_phase}}) {
    if (value == standard) config.erase(key);
  }
  return {{"config", config},
          {"flags", to_string(flags_)},
          {"seed", seed_},
          {"obs_dim", data_.obs_dim()},
          {"act_dim", data_.act_dim()},
          {"state_dim", config_.state_dim},
          {"dataset", data_.fingerprint()}};
}

Status TrainingJob::resume(TrainOutcome& outcome) {
  Result<ResumeState> state = read_resume_state(state_path());
  if (!state.ok()) {
    if (state.status().code() == Status::Code::kNotFound) return Status::Ok();  // fresh start
    return Status::IoError(state.status().message());
  }
  if (state->identity != identity()) {
    return Status::FailedPrecondition(state_path() +
                                      ": the resume state belongs to another job (config, "
                                      "flags, seed or dataset differ)");
  }
  std::vector<ParameterRef<float>> params = model_.parameters();
  Status s = restore_parameters(state->parameters, params);
  if (!s.ok()) return Status::IoError(state_path() + ": " + s.message());
  size_t next = 0;
  for (TdAmsGrad<float>& opt : optimizers_) {
    const size_t count = opt.parameters().size();
    if (next + count > state->optimizer.size()) {
      return Status::IoError(state_path() + ": optimizer state is incomplete");
    }
    std::vector<TensorOptimizerState<float>> part(state->optimizer.begin() + next,
                                                  state->optimizer.begin() + next + count);
    s = opt.restore(part);
    if (!s.ok()) return Status::IoError(state_path() + ": " + s.message());
    next += count;
  }
  shuffle_rng_.restore(state->shuffle_rng);
  noise_rng_.restore(state->noise_rng);
  outcome.epochs = state->epochs;
  // A state saved before the validation objective existed has no best epoch yet: its epochs
  // have no val_loss, so the best is chosen among those trained from now on.
  best_parameters_ = state->best_parameters;
  return Status::Ok();
}

Status TrainingJob::save_state(const TrainOutcome& outcome, int epoch) {
  ResumeState state;
  state.identity = identity();
  state.epoch = epoch;
  state.epochs = outcome.epochs;
  state.parameters = copy_parameters(model_.parameters());
  state.best_parameters = best_parameters_;
  for (const TdAmsGrad<float>& opt : optimizers_) {
    for (TensorOptimizerState<float>& t : opt.state()) state.optimizer.push_back(std::move(t));
  }
  state.shuffle_rng = shuffle_rng_.state();
  state.noise_rng = noise_rng_.state();
  std::error_code ec;
  std::filesystem::create_directories(hooks_.state_dir, ec);
  return write_resume_state(state_path(), state);
}

void TrainingJob::size_buffers(Index batch) {
  if (obs_.rows() == batch) return;
  obs_.resize(batch, data_.obs_dim());
  obs_next_.resize(batch, data_.obs_dim());
  act_.resize(batch, data_.act_dim());
  weight_.resize(batch);
  noise_.state.resize(batch, config_.state_dim);
  noise_.action.resize(batch, data_.act_dim());
}

// ε_s then ε_a, row-major, from the job's noise stream.
void TrainingJob::draw_noise() {
  for (Index i = 0; i < noise_.state.size(); ++i) {
    noise_.state.data()[i] = static_cast<float>(noise_rng_.normal());
  }
  for (Index i = 0; i < noise_.action.size(); ++i) {
    noise_.action.data()[i] = static_cast<float>(noise_rng_.normal());
  }
}

// The batch walked through time, one optimizer step per time step (docs/model.md#training).
Status TrainingJob::train_batch(int epoch, long steps_per_epoch, long& step, double& loss_sum) {
  const int steps = batch_.steps();
  for (int t = 0; t < steps; ++t) {
    if (hooks_.cancel != nullptr && hooks_.cancel->load(std::memory_order_relaxed)) {
      return Status::Cancelled("cancelled at " + at_step(epoch, step + 1));
    }
    Status read = batch_.read_step(t, obs_, obs_next_, act_);
    if (!read.ok()) return read;
    batch_.weights(t, weight_);
    draw_noise();
    model_.forward(obs_, act_, &noise_);
    const double loss =
        model_.loss(obs_next_, act_, weight_, config_.beta1, config_.beta2, config_.beta3);
    ++step;
    if (!std::isfinite(loss)) {
      return Status::FailedPrecondition("the loss became non-finite at " + at_step(epoch, step));
    }
    model_.backward_and_advance();  // each module's optimizer steps as its gradients are done
    loss_sum += loss;
    if (hooks_.on_progress) hooks_.on_progress(epoch, step, steps_per_epoch, loss);
  }
  return Status::Ok();
}

Status TrainingJob::train_epoch(int epoch, EpochRecord& record) {
  const auto start = std::chrono::steady_clock::now();
  std::vector<int> order = train_;
  shuffle_indices(order, shuffle_rng_);
  const auto batches = cut_batches(static_cast<int>(order.size()), config_.batch);
  long steps_per_epoch = 0;
  for (const auto& [begin, end] : batches) {
    int longest = 0;
    for (int i = begin; i < end; ++i) {
      longest = std::max(longest, data_.trajectories()[order[i]].steps);
    }
    steps_per_epoch += std::max(0, longest - 1);
  }
  long step = 0;
  double loss_sum = 0;
  for (const auto& [begin, end] : batches) {
    batch_.assign(data_, order.data() + begin, end - begin);
    size_buffers(end - begin);
    model_.begin_batch(end - begin);
    Status s = train_batch(epoch, steps_per_epoch, step, loss_sum);
    if (!s.ok()) return s;
  }
  record.epoch = epoch;
  record.loss = step > 0 ? loss_sum / static_cast<double>(step) : kNaN;
  const bool open_loop = epoch % config_.val_open_loop_every == 0 || epoch == config_.epochs;
  Result<SplitMetrics> val =
      evaluate(split_indices(data_, "val"), nullptr, open_loop, &record.val_loss);
  if (!val.ok()) return val.status();
  record.val = *val;
  record.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return Status::Ok();
}

// Every trajectory walked with the means (no sampling), in batches of config.batch.
Result<SplitMetrics> TrainingJob::evaluate(const std::vector<int>& indices,
                                           std::vector<LatentTrajectory>* latents,
                                           bool open_loop_errors, double* loss) {
  ErrorSums sums;
  double loss_sum = 0;
  long loss_rows = 0;
  OpenLoopEvaluator open_loop(data_, OpenLoopOptions{});
  const int s_dim = config_.state_dim;
  for (const auto& [begin, end] : cut_batches(static_cast<int>(indices.size()), config_.batch)) {
    batch_.assign(data_, indices.data() + begin, end - begin);
    if (open_loop_errors) open_loop.begin_batch(indices.data() + begin, end - begin);
    size_buffers(end - begin);
    model_.begin_batch(end - begin);
    const size_t first = latents != nullptr ? latents->size() : 0;
    if (latents != nullptr) {
      for (int b = 0; b < batch_.size(); ++b) {
        const TrajectoryInfo& traj = data_.trajectories()[batch_.trajectory(b)];
        LatentTrajectory lt;
        lt.trajectory = batch_.trajectory(b);
        lt.split = traj.split;
        lt.labels = traj.labels;
        lt.states = MatrixF::Zero(std::max(0, traj.steps - 1), s_dim);
        latents->push_back(std::move(lt));
      }
    }
    for (int t = 0; t < batch_.steps(); ++t) {
      Status read = batch_.read_step(t, obs_, obs_next_, act_);
      if (!read.ok()) return read;
      // Steps an open-loop run walked already take its feat_a (the same numbers, computed once).
      // The objective needs the priors too (with no noise the outputs are forward_means').
      const bool reuse = open_loop_errors && open_loop.has_action_features(t);
      const bool priors = loss != nullptr;
      if (reuse) {
        model_.forward_with_action_features(obs_, open_loop.action_features(t), priors);
      } else if (priors) {
        model_.forward(obs_, act_, nullptr);
      } else {
        model_.forward_means(obs_, act_);
      }
      if (priors) {
        batch_.weights(t, weight_);
        int active = 0;
        for (int b = 0; b < batch_.size(); ++b) active += batch_.active(b, t) ? 1 : 0;
        // L_t weighs each active row 1/B: times B, the sum of the rows' losses.
        loss_sum +=
            model_.loss(obs_next_, act_, weight_, config_.beta1, config_.beta2, config_.beta3) *
            batch_.size();
        loss_rows += active;
      }
      for (int b = 0; b < batch_.size(); ++b) {
        if (!batch_.active(b, t)) continue;
        sums.obs += squared_error(model_.observation_pred(), obs_next_, b);
        sums.action += squared_error(model_.action_used(), act_, b);
        sums.policy += squared_error(model_.policy_mean(), act_, b);
        sums.obs_count += data_.obs_dim();
        sums.act_count += data_.act_dim();
        if (latents != nullptr) (*latents)[first + b].states.row(t) = model_.state_mean().row(b);
      }
      if (reuse) {
        model_.advance_state();
      } else {
        model_.advance();
      }
      if (!open_loop_errors) continue;
      Status s = open_loop.after_step(model_, batch_, t, obs_next_);
      if (!s.ok()) return s;
    }
  }
  if (loss != nullptr) *loss = loss_rows > 0 ? loss_sum / static_cast<double>(loss_rows) : kNaN;
  SplitMetrics metrics = sums.metrics();
  metrics.rollout_obs_mse = open_loop.memory_mse();
  metrics.dyn_rollout_obs_mse = open_loop.dynamics_mse();
  return metrics;
}

Status TrainingJob::write_checkpoint(const std::string& path, int epoch) {
  nlohmann::json config = to_json(config_);
  config["flags"] = to_string(flags_);
  config["obs_dim"] = data_.obs_dim();
  config["act_dim"] = data_.act_dim();
  config["state_dim"] = config_.state_dim;
  config["seed"] = seed_;
  config["normalization"] = normalization_json(data_.normalization());
  SafetensorsFile file = model_checkpoint(model_, config);
  file.metadata["epoch"] = std::to_string(epoch);
  return write_safetensors(path, file);
}

Status TrainingJob::finish_best(TrainOutcome& outcome) {
  const int last = static_cast<int>(outcome.epochs.size());
  const int best = best_epoch(outcome.epochs);
  outcome.best_epoch = best > 0 ? best : last;
  if (outcome.best_epoch == last) {
    outcome.best_test = outcome.test;
  } else {
    std::vector<ParameterRef<float>> params = model_.parameters();
    Status s = restore_parameters(best_parameters_, params);
    if (!s.ok()) return Status::Internal("the best epoch's parameters: " + s.message());
    Result<SplitMetrics> test = evaluate(split_indices(data_, "test"), nullptr);
    if (!test.ok()) return test.status();
    outcome.best_test = *test;
  }
  if (hooks_.best_checkpoint_path.empty()) return Status::Ok();
  return write_checkpoint(hooks_.best_checkpoint_path, outcome.best_epoch);
}

Result<TrainOutcome> TrainingJob::run() {
  TrainOutcome outcome;
  if (hooks_.resume && !hooks_.state_dir.empty()) {
    Status s = resume(outcome);
    if (!s.ok()) return s;
  }
  for (int epoch = static_cast<int>(outcome.epochs.size()) + 1; epoch <= config_.epochs; ++epoch) {
    EpochRecord record;
    Status s = train_epoch(epoch, record);
    if (!s.ok()) return s;
    outcome.epochs.push_back(record);
    if (best_epoch(outcome.epochs) == epoch)
      best_parameters_ = copy_parameters(model_.parameters());
    if (!hooks_.state_dir.empty()) {
      s = save_state(outcome, epoch);
      if (!s.ok()) return s;
    }
    if (hooks_.on_epoch) hooks_.on_epoch(record);
  }
  // Test metrics, then the latent trajectories of every split with the final model.
  std::vector<LatentTrajectory> latents;
  Result<SplitMetrics> test = evaluate(split_indices(data_, "test"), &latents);
  if (!test.ok()) return test.status();
  outcome.test = *test;
  std::vector<int> other;
  for (size_t i = 0; i < data_.trajectories().size(); ++i) {
    const std::string& split = data_.trajectories()[i].split;
    if (split != "train" && split != "val" && split != "test") other.push_back(static_cast<int>(i));
  }
  for (const std::vector<int>& rest :
       {split_indices(data_, "train"), split_indices(data_, "val"), other}) {
    Result<SplitMetrics> done = evaluate(rest, &latents, false);
    if (!done.ok()) return done.status();
  }
  std::sort(latents.begin(), latents.end(),
            [](const LatentTrajectory& a, const LatentTrajectory& b) {
              return a.trajectory < b.trajectory;
            });
  outcome.latents = std::move(latents);
  if (!hooks_.checkpoint_path.empty()) {
    Status s = write_checkpoint(hooks_.checkpoint_path, static_cast<int>(outcome.epochs.size()));
    if (!s.ok()) return s;
  }
  Status s = finish_best(outcome);
  if (!s.ok()) return s;
  return outcome;
}

}  // namespace

Result<TrainOutcome> train(const JobData& data, const TrainConfig& config, const Flags& flags,
                           uint64_t seed, const TrainHooks& hooks) {
  Status s = check_job(data, config);
  if (!s.ok()) return s;
  TrainHooks local = hooks;
  local.threads = std::max(1, hooks.threads);
  Result<TrainOutcome> result = Status::Internal("training did not run");
  tbb::task_arena arena(local.threads);
  arena.execute([&] {
    TrainingJob job(data, config, flags, seed, local);
    result = job.run();
  });
  return result;
}

Result<TrainOutcome> train(const Dataset& dataset, const TrainConfig& config, const Flags& flags,
                           uint64_t seed, const TrainHooks& hooks) {
  Result<std::string> scratch = temp_folder();
  if (!scratch.ok()) return scratch.status();
  Result<JobData> data = stage_dataset(dataset, *scratch);
  if (!data.ok()) return data.status();
  return train(*data, config, flags, seed, hooks);
}

nlohmann::json metrics_json(const nlohmann::json& config, const TrainOutcome& outcome) {
  nlohmann::json epochs = nlohmann::json::array();
  for (const EpochRecord& r : outcome.epochs) epochs.push_back(to_json(r));
  return {{"config", config},
          {"epochs", epochs},
          {"test", to_json(outcome.test)},
          {"best_epoch", outcome.best_epoch},
          {"best_test", to_json(outcome.best_test)}};
}

std::string latent_csv(const TrainOutcome& outcome) {
  std::set<std::string> keys;
  Index dim = 0;
  for (const LatentTrajectory& lt : outcome.latents) {
    for (const auto& [k, v] : lt.labels) keys.insert(k);
    dim = std::max(dim, lt.states.cols());
  }
  std::ostringstream out;
  out << "trajectory,split";
  for (const std::string& k : keys) out << ',' << csv_field(k);
  out << ",step";
  for (Index k = 0; k < dim; ++k) out << ",s" << k;
  out << '\n';
  out.precision(9);  // float32 round trip
  for (const LatentTrajectory& lt : outcome.latents) {
    std::string prefix = std::to_string(lt.trajectory) + ',' + csv_field(lt.split);
    for (const std::string& k : keys) {
      auto it = lt.labels.find(k);
      prefix += ',' + (it == lt.labels.end() ? std::string() : csv_field(it->second));
    }
    for (Index t = 0; t < lt.states.rows(); ++t) {
      out << prefix << ',' << t;
      for (Index k = 0; k < lt.states.cols(); ++k) out << ',' << lt.states(t, k);
      out << '\n';
    }
  }
  return out.str();
}

}  // namespace phri
