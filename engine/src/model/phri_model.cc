#include "phri/phri_model.h"

#include <tbb/parallel_invoke.h>

#include <type_traits>

#include "phri/normal.h"
#include "phri/student_t.h"

namespace phri {

const char* const kModuleNames[kNumModules] = {"feat_s",  "feat_a", "prior_s", "enc_s",
                                               "prior_a", "policy", "dyn",     "dec"};

namespace {

template <typename F, typename G>
void run_both(bool parallel, const F& f, const G& g) {
  if (parallel) {
    tbb::parallel_invoke(f, g);
  } else {
    f();
    g();
  }
}

// Scales row b of m by w_b: the batch mean of docs/model.md#modules applied to one term's
// gradients.
template <typename T>
void scale_rows(Matrix<T>& m, const Vector<T>& w) {
  m.array().colwise() *= w.array();
}

}  // namespace

template <typename T>
PhriModel<T>::PhriModel(const ModelShape& shape, const Flags& flags, Rng& init, Rng& rc_s_rng,
                        Rng& rc_a_rng)
    : shape_(shape), flags_(flags) {
  const int o = shape.obs_dim, a = shape.act_dim, s = shape.state_dim;
  const int n = shape.n_rc, h = shape.hidden, f = shape.history_dim;
  rc_s_ = Reservoir::create(n, s, flags.complex_rc, rc_s_rng, false, shape.knobs);
  rc_a_ = Reservoir::create(n, a, flags.complex_rc, rc_a_rng, false, shape.knobs);
  // Module order of docs/model.md#modules (and of the checkpoint).
  feat_s_ = Fcn<T>(n, h, f, init);
  feat_a_ = Fcn<T>(n, h, f, init);
  prior_s_ = Fcn<T>(f, h, 2 * s, init);
  enc_s_ = Fcn<T>(o + f, h, 2 * s, init);
  prior_a_ = Fcn<T>(f, h, 2 * a, init);
  policy_ = Fcn<T>(s + f, h, 2 * a, init);
  dyn_ = Fcn<T>(s + a, h, s, init);
  dec_ = Fcn<T>(s, h, 3 * o, init);
}

template <typename T>
Fcn<T>& PhriModel<T>::module(int m) {
  Fcn<T>* modules[kNumModules] = {&feat_s_,  &feat_a_, &prior_s_, &enc_s_,
                                  &prior_a_, &policy_, &dyn_,     &dec_};
  return *modules[m];
}

template <typename T>
void PhriModel<T>::begin_batch(Index batch) {
  const int o = shape_.obs_dim, a = shape_.act_dim, s = shape_.state_dim;
  const int n = shape_.n_rc, f = shape_.history_dim;
  hs_.reset(batch, n);
  ha_.reset(batch, n);
  if (batch == batch_) return;
  batch_ = batch;
  if constexpr (!std::is_same_v<T, float>) {
    re_s_.resize(n, batch);
    re_a_.resize(n, batch);
  }
  enc_in_.resize(batch, o + f);
  pol_in_.resize(batch, s + f);
  dyn_in_.resize(batch, s + a);
  rc_in_s_.resize(batch, s);
  rc_in_a_.resize(batch, a);
  lp_obs_.resize(batch);
  kl_s_.resize(batch);
  kl_a_.resize(batch);
  lp_act_.resize(batch);
  d_dec_.resize(batch, 3 * o);
  d_enc_.resize(batch, 2 * s);
  d_prior_s_.resize(batch, 2 * s);
  d_pol_.resize(batch, 2 * a);
  d_prior_a_.resize(batch, 2 * a);
  d_next_.resize(batch, s);
  d_dyn_in_.resize(batch, s + a);
  d_pol_in_.resize(batch, s + f);
  d_enc_in_.resize(batch, o + f);
  d_state_.resize(batch, s);
}

// --- forward ------------------------------------------------------------------------------

// Re h_{t-1} [N, B] as the feature layers read it: the state's plane itself in float (the
// reservoir's next step leaves it unchanged, so it serves the backward too), a copy in T else.
template <typename T>
Eigen::Ref<const Matrix<T>> PhriModel<T>::history(const ReservoirState& state, Matrix<T>& copy) {
  if constexpr (std::is_same_v<T, float>) {
    return state.re.leftCols(state.batch);
  } else {
    copy = state.re.leftCols(state.batch).template cast<T>();
    return copy;
  }
}

// feat_s(Re h^s_{t-1}) → prior_s (when asked), and enc_s([o_t, feat_s]) → s_t = μ_q (+ σ_q⊙ε).
template <typename T>
void PhriModel<T>::forward_state_branch(const Matrix<T>& obs, const StepNoise<T>* noise,
                                        bool prior) {
  const int o = shape_.obs_dim, s = shape_.state_dim, f = shape_.history_dim;
  const Matrix<T>& feat = feat_s_.forward_transposed(history(hs_, re_s_));
  prior_s_out_ = prior ? &prior_s_.forward(feat) : nullptr;
  enc_in_.leftCols(o) = obs;
  enc_in_.rightCols(f) = feat;
  enc_out_ = &enc_s_.forward(enc_in_);
  auto state = pol_in_.leftCols(s);
  if (noise != nullptr) {
    normal_sample<T>(*enc_out_, noise->state, state);
  } else {
    state = enc_out_->leftCols(s);
  }
  dyn_in_.leftCols(s) = state;
  rc_in_s_ = state.template cast<float>();
}

// feat_a(Re h^a_{t-1}) → prior_a (when asked).
template <typename T>
void PhriModel<T>::forward_action_branch(bool prior) {
  const int f = shape_.history_dim;
  const Matrix<T>& feat = feat_a_.forward_transposed(history(ha_, re_a_));
  prior_a_out_ = prior ? &prior_a_.forward(feat) : nullptr;
  pol_in_.rightCols(f) = feat;
}

// policy([s_t, feat_a]) → ã_t; dyn([s_t, ã_t or ones]) → s_{t+1}; dec(s_{t+1}).
template <typename T>
void PhriModel<T>::forward_joint() {
  const int a = shape_.act_dim;
  pol_out_ = &policy_.forward(pol_in_);
  auto action = dyn_in_.rightCols(a);
  if (!flags_.dynamics) {
    action.setOnes();  // −D: actions cannot affect s_{t+1}
  } else if (noise_ != nullptr) {
    normal_sample<T>(*pol_out_, noise_->action, action);
  } else {
    action = pol_out_->leftCols(a);
  }
  dyn_out_ = &dyn_.forward(dyn_in_);
  dec_out_ = &dec_.forward(*dyn_out_);
}

template <typename T>
void PhriModel<T>::forward_step(const Matrix<T>& obs, const Matrix<T>& act,
                                const StepNoise<T>* noise, bool priors) {
  eigen_assert(obs.rows() == batch_ && act.rows() == batch_);
  noise_ = noise;
  rc_in_a_ = act.template cast<float>();
  run_both(
      parallel_, [&] { forward_state_branch(obs, noise, priors); },
      [&] { forward_action_branch(priors); });
  forward_joint();
}

template <typename T>
void PhriModel<T>::forward(const Matrix<T>& obs, const Matrix<T>& act, const StepNoise<T>* noise) {
  forward_step(obs, act, noise, true);
}

template <typename T>
void PhriModel<T>::forward_means(const Matrix<T>& obs, const Matrix<T>& act) {
  forward_step(obs, act, nullptr, false);
}

template <typename T>
void PhriModel<T>::forward_open_loop(const Matrix<T>& act, const Matrix<T>* state) {
  eigen_assert(act.rows() == batch_ && (state == nullptr || state->rows() == batch_));
  const int s = shape_.state_dim;
  noise_ = nullptr;
  rc_in_a_ = act.template cast<float>();
  run_both(
      parallel_,
      [&] {
        const Matrix<T>& feat = feat_s_.forward_transposed(history(hs_, re_s_));
        prior_s_out_ = &prior_s_.forward(feat);
        auto used = pol_in_.leftCols(s);
        if (state != nullptr) {
          used = *state;
        } else {
          used = prior_s_out_->leftCols(s);
        }
        dyn_in_.leftCols(s) = used;
        rc_in_s_ = used.template cast<float>();
      },
      [&] { forward_action_branch(false); });
  forward_joint();
}

template <typename T>
void PhriModel<T>::forward_joint_with_state(const Matrix<T>& state) {
  eigen_assert(state.rows() == batch_);
  const int s = shape_.state_dim;
  pol_in_.leftCols(s) = state;
  dyn_in_.leftCols(s) = state;
  forward_joint();
}

template <typename T>
void PhriModel<T>::forward_with_action_features(const Matrix<T>& obs,
                                                const Eigen::Ref<const Matrix<T>>& feat_a,
                                                bool priors) {
  eigen_assert(obs.rows() == batch_ && feat_a.rows() == batch_ &&
               feat_a.cols() == shape_.history_dim);
  noise_ = nullptr;
  forward_state_branch(obs, nullptr, priors);
  pol_in_.rightCols(shape_.history_dim) = feat_a;
  prior_a_out_ = priors ? &prior_a_.forward(pol_in_.rightCols(shape_.history_dim)) : nullptr;
  forward_joint();
}

namespace {

void copy_planes(const ReservoirState& from, ReservoirState& to) {
  to.batch = from.batch;
  to.re = from.re;
  to.im = from.im;
}

}  // namespace

template <typename T>
void PhriModel<T>::save_memory(ReservoirState& s, ReservoirState& a) const {
  copy_planes(hs_, s);
  copy_planes(ha_, a);
}

template <typename T>
void PhriModel<T>::restore_memory(const ReservoirState& s, const ReservoirState& a) {
  eigen_assert(s.batch == batch_ && a.batch == batch_);
  copy_planes(s, hs_);
  copy_planes(a, ha_);
}

template <typename T>
void PhriModel<T>::save_state_memory(ReservoirState& s) const {
  copy_planes(hs_, s);
}

template <typename T>
void PhriModel<T>::restore_state_memory(const ReservoirState& s) {
  eigen_assert(s.batch == batch_);
  copy_planes(s, hs_);
}

// --- loss ---------------------------------------------------------------------------------

template <typename T>
double PhriModel<T>::loss(const Matrix<T>& obs_next, const Matrix<T>& act,
                          const Vector<T>& row_weight, double beta1, double beta2, double beta3) {
  eigen_assert(prior_s_out_ != nullptr && prior_a_out_ != nullptr);  // after forward() only
  const bool aux = flags_.auxiliary;
  // eq. (loss_total), term by term, each with its gradient at the heads.
  normal_kl<T>(*enc_out_, *prior_s_out_, kl_s_);
  normal_kl<T>(*pol_out_, *prior_a_out_, kl_a_);
  if (aux) normal_log_prob<T>(*pol_out_, act, lp_act_);

  d_dec_.setZero();
  student_t_log_prob_and_backward<T>(*dec_out_, obs_next, lp_obs_, T(-1), d_dec_);
  d_enc_.setZero();
  d_prior_s_.setZero();
  normal_kl_backward<T>(*enc_out_, *prior_s_out_, T(beta1), d_enc_, d_prior_s_);
  d_pol_.setZero();
  d_prior_a_.setZero();
  normal_kl_backward<T>(*pol_out_, *prior_a_out_, T(beta2), d_pol_, d_prior_a_);
  if (aux) normal_log_prob_backward<T>(*pol_out_, act, T(-beta3), d_pol_);
  scale_rows(d_dec_, row_weight);
  scale_rows(d_enc_, row_weight);
  scale_rows(d_prior_s_, row_weight);
  scale_rows(d_pol_, row_weight);
  scale_rows(d_prior_a_, row_weight);

  double total = 0;
  for (Index b = 0; b < batch_; ++b) {
    double row = -double(lp_obs_[b]) + beta1 * double(kl_s_[b]) + beta2 * double(kl_a_[b]);
    if (aux) row -= beta3 * double(lp_act_[b]);
    total += double(row_weight[b]) * row;
  }
  return total;
}

// --- backward -----------------------------------------------------------------------------

// ∂L/∂s_t into q's head (reparameterization), then enc_s, prior_s and feat_s.
template <typename T>
void PhriModel<T>::backward_state_branch() {
  const int s = shape_.state_dim, f = shape_.history_dim;
  if (noise_ != nullptr) {
    normal_sample_backward<T>(*enc_out_, noise_->state, d_state_, d_enc_);
  } else {
    d_enc_.leftCols(s) += d_state_;
  }
  enc_s_.backward(d_enc_, d_enc_in_);
  gradients_done(kEncS);
  auto d_feat = d_enc_in_.rightCols(f);
  prior_s_.backward_add(d_prior_s_, d_feat);
  gradients_done(kPriorS);
  feat_s_.backward(d_feat);  // the reservoir state is a constant
  gradients_done(kFeatS);
}

template <typename T>
void PhriModel<T>::backward_action_branch() {
  const int f = shape_.history_dim;
  auto d_feat = d_pol_in_.rightCols(f);
  prior_a_.backward_add(d_prior_a_, d_feat);
  gradients_done(kPriorA);
  feat_a_.backward(d_feat);
  gradients_done(kFeatA);
}

template <typename T>
void PhriModel<T>::backward() {
  const int a = shape_.act_dim, s = shape_.state_dim;
  dec_.backward(d_dec_, d_next_);
  gradients_done(kDec);
  dyn_.backward(d_next_, d_dyn_in_);
  gradients_done(kDyn);
  if (flags_.dynamics) {  // +D: the prediction loss reaches the policy through ã_t
    if (noise_ != nullptr) {
      normal_sample_backward<T>(*pol_out_, noise_->action, d_dyn_in_.rightCols(a), d_pol_);
    } else {
      d_pol_.leftCols(a) += d_dyn_in_.rightCols(a);
    }
  }
  policy_.backward(d_pol_, d_pol_in_);
  gradients_done(kPolicy);
  d_state_ = d_dyn_in_.leftCols(s) + d_pol_in_.leftCols(s);
  run_both(
      parallel_, [&] { backward_state_branch(); }, [&] { backward_action_branch(); });
}

template <typename T>
void PhriModel<T>::advance_state() {
  rc_s_.step(rc_in_s_, hs_);
}

template <typename T>
void PhriModel<T>::advance_action() {
  rc_a_.step(rc_in_a_, ha_);
}

template <typename T>
void PhriModel<T>::advance() {
  run_both(
      parallel_, [&] { advance_state(); }, [&] { advance_action(); });
}

template <typename T>
void PhriModel<T>::backward_and_advance() {
  if (!parallel_) {
    backward();
    advance();
    return;
  }
  tbb::parallel_invoke([&] { backward(); }, [&] { advance_state(); }, [&] { advance_action(); });
}

// --- outputs and parameters ---------------------------------------------------------------

template <typename T>
Eigen::Ref<const Matrix<T>> PhriModel<T>::state_mean() const {
  return enc_out_->leftCols(shape_.state_dim);
}

template <typename T>
Eigen::Ref<const Matrix<T>> PhriModel<T>::state_used() const {
  return pol_in_.leftCols(shape_.state_dim);
}

template <typename T>
Eigen::Ref<const Matrix<T>> PhriModel<T>::policy_mean() const {
  return pol_out_->leftCols(shape_.act_dim);
}

template <typename T>
Eigen::Ref<const Matrix<T>> PhriModel<T>::action_used() const {
  return dyn_in_.rightCols(shape_.act_dim);
}

template <typename T>
Eigen::Ref<const Matrix<T>> PhriModel<T>::action_features() const {
  return pol_in_.rightCols(shape_.history_dim);
}

template <typename T>
Eigen::Ref<const Matrix<T>> PhriModel<T>::observation_pred() const {
  return dec_out_->leftCols(shape_.obs_dim);
}

template <typename T>
std::vector<ParameterRef<T>> PhriModel<T>::parameters() {
  std::vector<ParameterRef<T>> out;
  for (int m = 0; m < kNumModules; ++m) module(m).collect_parameters(kModuleNames[m], out);
  return out;
}

template <typename T>
std::vector<ParameterRef<T>> PhriModel<T>::module_parameters(int m) {
  std::vector<ParameterRef<T>> out;
  module(m).collect_parameters(kModuleNames[m], out);
  return out;
}

template <typename T>
void PhriModel<T>::zero_grad() {
  for (int m = 0; m < kNumModules; ++m) module(m).zero_grad();
}

template <typename T>
PhriModel<T> job_model(const ModelShape& shape, const Flags& flags, uint64_t seed) {
  const Rng job(seed);
  Rng init = job.split(1), rc_s = job.split(2), rc_a = job.split(3);
  return PhriModel<T>(shape, flags, init, rc_s, rc_a);
}

template class PhriModel<float>;
template class PhriModel<double>;
template PhriModel<float> job_model(const ModelShape&, const Flags&, uint64_t);
template PhriModel<double> job_model(const ModelShape&, const Flags&, uint64_t);

}  // namespace phri
