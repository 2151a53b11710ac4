#include "phri/td_amsgrad.h"

#include <algorithm>
#include <cmath>

namespace phri {
namespace {

// Elements per partial sum of the distance: summed in T (vectorized), the partial sums in
// double, so that large tensors keep their precision.
constexpr Index kDistanceChunk = 256;
// Elements per block of the update pass.
constexpr Index kUpdateChunk = 512;

template <typename T>
using ArrayMap = Eigen::Map<Eigen::Array<T, Eigen::Dynamic, 1>>;

// Σ (g − m)²/(v + ε) over one tensor, from m and v before this step.
template <typename T>
double squared_distance(const ArrayMap<T>& g, const ArrayMap<T>& m, const ArrayMap<T>& v, T eps) {
  double sum = 0;
  const Index n = g.size();
  for (Index i = 0; i < n; i += kDistanceChunk) {
    const Index len = std::min(kDistanceChunk, n - i);
    sum += static_cast<double>(
        ((g.segment(i, len) - m.segment(i, len)).square() / (v.segment(i, len) + eps)).sum());
  }
  return sum;
}

}  // namespace

template <typename T>
TdAmsGrad<T>::TdAmsGrad(std::vector<ParameterRef<T>> params, const OptimizerOptions& options)
    : params_(std::move(params)), options_(options) {
  slots_.resize(params_.size());
  for (size_t i = 0; i < params_.size(); ++i) {
    const size_t n = static_cast<size_t>(params_[i].size);
    slots_[i].m.assign(n, T(0));
    slots_[i].v.assign(n, T(0));
    slots_[i].v_max.assign(n, T(0));
    slots_[i].big_w = options_.beta1 / (1.0 - options_.beta1);
  }
}

template <typename T>
void TdAmsGrad<T>::step() {
  for (size_t i = 0; i < params_.size(); ++i) step_tensor<false>(params_[i], slots_[i]);
}

template <typename T>
void TdAmsGrad<T>::step_and_zero_grad() {
  for (size_t i = 0; i < params_.size(); ++i) step_tensor<true>(params_[i], slots_[i]);
}

template <typename T>
template <bool kZeroGrad>
void TdAmsGrad<T>::step_tensor(const ParameterRef<T>& p, Slot& s) {
  const Index d = p.size;
  if (d == 0) return;
  ArrayMap<T> g(p.grad, d), theta(p.value, d);
  ArrayMap<T> m(s.m.data(), d), v(s.v.data(), d), v_max(s.v_max.data(), d);
  const OptimizerOptions& o = options_;
  const bool adam = o.kind == OptimizerOptions::Kind::kAdam;
  s.k += 1;

  // t-momentum weight of this gradient, in double (docs/model.md#optimizer-td-amsgrad).
  double beta_w = o.beta1, one_minus_beta_w = 1.0 - o.beta1;
  if (!adam) {
    const double nu = o.k_dof * static_cast<double>(d);
    const double w = (static_cast<double>(d) + nu) / (nu + squared_distance(g, m, v, T(o.eps)));
    beta_w = s.big_w / (s.big_w + w);
    one_minus_beta_w = w / (s.big_w + w);  // 1 − βw would round to 0 in float early on
    s.big_w = o.beta1 * (s.big_w + w);
  }

  const T bw = T(beta_w), one_minus_bw = T(one_minus_beta_w);
  const T b2 = T(o.beta2), one_minus_b2 = T(1.0 - o.beta2), decay = T(o.decay);
  const double k = static_cast<double>(s.k);
  // lr/(1 − β1^k) · m / (√v_max/√(1 − β2^k) + ε), with both sides multiplied by √(1 − β2^k):
  // one division and one square root per element.
  const double sqrt_bc2 = std::sqrt(1.0 - std::pow(o.beta2, k));
  const T step_size = T(o.lr / (1.0 - std::pow(o.beta1, k)) * sqrt_bc2);
  const T eps_bc2 = T(o.eps * sqrt_bc2);
  // Moments, decaying maximum and update, chunk by chunk so that the five arrays stay in L1
  // between the vectorized expressions.
  for (Index i = 0; i < d; i += kUpdateChunk) {
    const Index len = std::min(kUpdateChunk, d - i);
    const auto gi = g.segment(i, len);
    auto mi = m.segment(i, len);
    auto vi = v.segment(i, len);
    auto vmi = v_max.segment(i, len);
    mi = bw * mi + one_minus_bw * gi;
    vi = b2 * vi + one_minus_b2 * gi.square();
    if (adam)
      vmi = vi;
    else
      vmi = (decay * vmi).max(vi);
    theta.segment(i, len) -= step_size * (mi / (vmi.sqrt() + eps_bc2));
    if constexpr (kZeroGrad) g.segment(i, len).setZero();
  }
}

template <typename T>
void TdAmsGrad<T>::zero_grad() {
  phri::zero_grad(params_);
}

template <typename T>
std::vector<TensorOptimizerState<T>> TdAmsGrad<T>::state() const {
  std::vector<TensorOptimizerState<T>> out(params_.size());
  for (size_t i = 0; i < params_.size(); ++i) {
    out[i].name = params_[i].name;
    out[i].m = slots_[i].m;
    out[i].v = slots_[i].v;
    out[i].v_max = slots_[i].v_max;
    out[i].big_w = slots_[i].big_w;
    out[i].k = slots_[i].k;
  }
  return out;
}

template <typename T>
Status TdAmsGrad<T>::restore(const std::vector<TensorOptimizerState<T>>& state) {
  if (state.size() != params_.size())
    return Status::InvalidArgument("optimizer state has " + std::to_string(state.size()) +
                                   " tensors, expected " + std::to_string(params_.size()));
  for (size_t i = 0; i < params_.size(); ++i) {
    const auto& st = state[i];
    const size_t n = static_cast<size_t>(params_[i].size);
    if (st.name != params_[i].name)
      return Status::InvalidArgument("optimizer state tensor " + std::to_string(i) + " is '" +
                                     st.name + "', expected '" + params_[i].name + "'");
    if (st.m.size() != n || st.v.size() != n || st.v_max.size() != n)
      return Status::InvalidArgument("optimizer state of '" + st.name + "' has the wrong size");
    if (st.k < 0) return Status::InvalidArgument("optimizer state of '" + st.name + "' has k < 0");
  }
  for (size_t i = 0; i < params_.size(); ++i) {
    slots_[i].m = state[i].m;
    slots_[i].v = state[i].v;
    slots_[i].v_max = state[i].v_max;
    slots_[i].big_w = state[i].big_w;
    slots_[i].k = state[i].k;
  }
  return Status::Ok();
}

template class TdAmsGrad<float>;
template class TdAmsGrad<double>;

}  // namespace phri
