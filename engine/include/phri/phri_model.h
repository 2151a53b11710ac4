// The VRNN modified for pHRI (docs/model.md#modules, paper Fig. network): two reservoirs (rc_s,
// rc_a) hold the histories of the human state s and the robot action a; eight FCNs map them to the
// state estimate q(s_t | o_t, h^s), its prior, the policy π(a_t | s_t, h^a), its prior, the
// dynamics s_{t+1} = dyn(s_t, ã_t) and the Student-t decoder of o_{t+1}. Generic in dim o, a, s.
// Built from its own types (phri/model_options.h: ModelShape, Flags), nothing of training.
//
// One step t, for a batch of B trajectories:
//   forward(o_t, a_t, noise)  the network at the current reservoir states h_{t-1}
//   loss(o_{t+1}, a_t, w)     L_t of eq. (loss_total), and the gradients at the heads
//   backward()                accumulates ∂L_t/∂θ into every parameter gradient
//   advance()                 h^s_t = rc_s(s_t, h^s_{t-1}), h^a_t = rc_a(a_t, h^a_{t-1})
// Gradients flow through the sampled s_t (into enc_s) and ã_t (into policy, when +D), never
// through reservoir states. Every buffer is kept between steps: after the first step of a batch
// size nothing is allocated. Not thread-safe; a model may use TBB inside its calls (disjoint
// outputs only, so results never depend on the thread count).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "phri/fcn.h"
#include "phri/model_options.h"
#include "phri/parameter.h"
#include "phri/reservoir.h"
#include "phri/rng.h"
#include "phri/tensor.h"

namespace phri {

// The eight trainable modules, in initialization and checkpoint order.
inline constexpr int kNumModules = 8;
extern const char* const kModuleNames[kNumModules];  // feat_s, feat_a, prior_s, enc_s, ...
// Module indices, in that order.
enum ModuleIndex : int { kFeatS, kFeatA, kPriorS, kEncS, kPriorA, kPolicy, kDyn, kDec };

// Reparameterization noise of one step: ε_s [B, dim s] and ε_a [B, dim a].
template <typename T>
struct StepNoise {
  Matrix<T> state;
  Matrix<T> action;
};

template <typename T>
class PhriModel {
 public:
  // FCNs draw from init in module order (feat_s, feat_a, prior_s, enc_s, prior_a, policy, dyn,
  // dec); the reservoirs from their own streams. Real reservoirs for −C, complex for +C.
  PhriModel(const ModelShape& shape, const Flags& flags, Rng& init, Rng& rc_s_rng, Rng& rc_a_rng);

  const ModelShape& shape() const { return shape_; }
  const Flags& flags() const { return flags_; }
  // Runs the two branches and the reservoirs as parallel TBB tasks (default off).
  void set_parallel(bool parallel) { parallel_ = parallel; }

  // Starts B trajectories: h^s_{-1} = h^a_{-1} = 0. Allocates only when B changes.
  void begin_batch(Index batch);
  Index batch() const { return batch_; }

  // The network at step t: o_t [B, dim o] and a_t [B, dim a]. With noise, s_t = μ_q + σ_q⊙ε_s
  // and ã_t = μ_π + σ_π⊙ε_a (training); without, the means (evaluation). −D feeds the ones
  // vector to dyn instead of ã_t. noise must stay alive until backward().
  void forward(const Matrix<T>& obs, const Matrix<T>& act, const StepNoise<T>* noise);
  // forward(obs, act, nullptr) without prior_s and prior_a, which only loss() reads: the same
  // outputs for evaluation; loss() and backward() may not follow.
  void forward_means(const Matrix<T>& obs, const Matrix<T>& act);
  // L_t = Σ_b w_b·[−ln StudentT(o_{t+1}) + β1·KL(q‖prior_s) + β2·KL(π‖prior_a) − β3·ln π(a_t)]
  // for the last forward (β3 only with +A), in double; w [B] are the rows' shares of the batch
  // mean (1/B each, 0 for rows without the step). Prepares the head gradients for backward().
  double loss(const Matrix<T>& obs_next, const Matrix<T>& act, const Vector<T>& row_weight,
              double beta1, double beta2, double beta3);
  // Accumulates ∂L_t/∂θ of the last loss() into the parameter gradients (+=).
  void backward();
  // Called by backward() with a module's index (module()) as soon as that module's gradients
  // are final, so that its optimizer can run while they are still in cache (the other modules'
  // backward never reads its parameters). Runs on the thread of that branch; an empty function
  // (the default) calls nothing.
  void set_on_gradients_done(std::function<void(int)> f) { on_gradients_done_ = std::move(f); }
  // Moves the reservoirs one step with the s_t of the last forward and its true a_t.
  void advance();
  // backward() and advance() at once (independent: backward never reads reservoir states).
  void backward_and_advance();

  // The network at step t without reading o_t (open-loop prediction, evaluation only): s_t is
  // the mean of prior_s(feat_s(h^s_{t-1})) when state is null (memory-driven), else *state
  // [B, dim s] (dynamics-driven); the rest is forward_means(·, act). state_mean() is not
  // defined after it; loss() and backward() may not follow it.
  void forward_open_loop(const Matrix<T>& act, const Matrix<T>* state);
  // Right after forward_open_loop(act, nullptr) at the same step: policy, dyn and dec again
  // with s_t = state [B, dim s] (a dynamics-driven run beside the memory-driven one). feat_a is
  // that step's (h^a reads true actions only, so both runs share it); the reservoirs still
  // advance with the memory-driven s_t. Evaluation only, like forward_open_loop.
  void forward_joint_with_state(const Matrix<T>& state);
  // The reservoir states h^s, h^a (what the next step reads), to set back with
  // restore_memory(): an open-loop run branches off a trajectory and returns to it.
  void save_memory(ReservoirState& s, ReservoirState& a) const;
  void restore_memory(const ReservoirState& s, const ReservoirState& a);
  // forward_means(obs, ·) with feat_a(Re h^a_{t-1}) [B, history_dim] given instead of
  // computed: an open-loop run from an earlier start computed it at this step already (h^a
  // reads true actions only, so it is the same). Then advance_state() instead of advance(): h^a
  // stays where the run left it. Evaluation only; with priors, also prior_s and prior_a, so
  // that loss() may follow (backward() may not), as after forward(obs, act, nullptr).
  void forward_with_action_features(const Matrix<T>& obs, const Eigen::Ref<const Matrix<T>>& feat_a,
                                    bool priors = false);
  // h^s_t = rc_s(s_t, h^s_{t-1}) alone, with the s_t of the last forward.
  void advance_state();
  // h^s alone, saved and set back: an open-loop run that leaves h^a at its end.
  void save_state_memory(ReservoirState& s) const;
  void restore_state_memory(const ReservoirState& s);

  // Outputs of the last forward, [B, ·] views valid until the next forward.
  Eigen::Ref<const Matrix<T>> state_mean() const;             // μ_q
  Eigen::Ref<const Matrix<T>> state_used() const;             // s_t fed to policy and dyn
  Eigen::Ref<const Matrix<T>> policy_mean() const;            // μ_π
  const Matrix<T>& policy_head() const { return *pol_out_; }  // [μ_π | raw scale]
  Eigen::Ref<const Matrix<T>> action_used() const;            // ã_t or ones, what dyn received
  Eigen::Ref<const Matrix<T>> observation_pred() const;       // Student-t loc of o_{t+1}
  const Matrix<T>& next_state() const { return *dyn_out_; }   // dyn(s_t, ã_t) [B, dim s]
  Eigen::Ref<const Matrix<T>> action_features() const;        // feat_a [B, history_dim]

  // Every trainable tensor, module by module in checkpoint order, with PyTorch names
  // ("feat_s.0.weight", ...). Views into this model.
  std::vector<ParameterRef<T>> parameters();
  // The tensors of module m (kModuleNames[m]).
  std::vector<ParameterRef<T>> module_parameters(int m);
  void zero_grad();

  Fcn<T>& module(int m);
  const Reservoir& rc_s() const { return rc_s_; }
  const Reservoir& rc_a() const { return rc_a_; }
  // Reservoir states, for tests (h of the current step).
  const ReservoirState& rc_s_state() const { return hs_; }
  const ReservoirState& rc_a_state() const { return ha_; }

 private:
  static Eigen::Ref<const Matrix<T>> history(const ReservoirState& state, Matrix<T>& copy);
  // forward() (priors) or forward_means() (no priors).
  void forward_step(const Matrix<T>& obs, const Matrix<T>& act, const StepNoise<T>* noise,
                    bool priors);
  // prior: also run prior_s / prior_a (what loss() needs); otherwise their outputs are null.
  void forward_state_branch(const Matrix<T>& obs, const StepNoise<T>* noise, bool prior);
  void forward_action_branch(bool prior);
  void forward_joint();
  void backward_state_branch();
  void backward_action_branch();
  void advance_action();
  void gradients_done(int m) const {
    if (on_gradients_done_) on_gradients_done_(m);
  }

  ModelShape shape_;
  Flags flags_;
  bool parallel_ = false;
  std::function<void(int)> on_gradients_done_;
  Index batch_ = -1;

  Reservoir rc_s_, rc_a_;
  ReservoirState hs_, ha_;
  Fcn<T> feat_s_, feat_a_, prior_s_, enc_s_, prior_a_, policy_, dyn_, dec_;

  // Forward buffers (inputs of the FCNs must outlive their backward).
  // Re h_{t-1} [N, B] in T (T = float: unused, the feature layers read the reservoirs' planes).
  Matrix<T> re_s_, re_a_;
  Matrix<T> enc_in_;           // [o_t | feat_s]
  Matrix<T> pol_in_;           // [s_t | feat_a]
  Matrix<T> dyn_in_;           // [s_t | ã_t or ones]
  MatrixF rc_in_s_, rc_in_a_;  // s_t and a_t for the reservoirs
  const StepNoise<T>* noise_ = nullptr;
  // Outputs of the FCNs (their internal buffers).
  const Matrix<T>* prior_s_out_ = nullptr;
  const Matrix<T>* enc_out_ = nullptr;
  const Matrix<T>* prior_a_out_ = nullptr;
  const Matrix<T>* pol_out_ = nullptr;
  const Matrix<T>* dyn_out_ = nullptr;
  const Matrix<T>* dec_out_ = nullptr;

  // Loss terms per row and gradients at the heads (layouts of the heads).
  Vector<T> lp_obs_, kl_s_, kl_a_, lp_act_;
  Matrix<T> d_dec_, d_enc_, d_prior_s_, d_pol_, d_prior_a_;
  // Backward buffers.
  Matrix<T> d_next_;    // ∂L/∂s_{t+1}
  Matrix<T> d_dyn_in_;  // ∂L/∂[s_t | ã_t]
  Matrix<T> d_pol_in_;  // ∂L/∂[s_t | feat_a]
  Matrix<T> d_enc_in_;  // ∂L/∂[o_t | feat_s]
  Matrix<T> d_state_;   // ∂L/∂s_t
};

// The model of a job seed: FCNs drawn from Rng(seed).split(1), rc_s from split(2), rc_a from
// split(3) (the trainer's other streams, shuffling and noise, are split(4) and split(5)).
template <typename T>
PhriModel<T> job_model(const ModelShape& shape, const Flags& flags, uint64_t seed);

}  // namespace phri
