// td-AmsGrad (docs/model.md#optimizer-td-amsgrad): t-momentum (a Student-t-weighted first moment
// that discounts outlier gradients) with a decaying AmsGrad maximum of the second moment; plain
// Adam as an option. State per parameter tensor: m, v, v_max (in T), W (double) and the step count
// k. One vectorized pass per tensor for the distance and one for the update; step() allocates
// nothing. Not thread-safe.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "phri/parameter.h"
#include "phri/status.h"

namespace phri {

struct OptimizerOptions {
  enum class Kind { kTdAmsGrad, kAdam };
  Kind kind = Kind::kTdAmsGrad;
  double lr = 1e-4;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
  double k_dof = 1.0;    // ν = k_dof·d
  double decay = 0.999;  // λ: v_max ← max(λ·v_max, v)
};

// The exportable state of one tensor (resume files): plain vectors.
template <typename T>
struct TensorOptimizerState {
  std::string name;
  std::vector<T> m, v, v_max;
  double big_w = 0;  // W of docs/model.md#optimizer-td-amsgrad
  int64_t k = 0;     // steps taken
};

template <typename T>
class TdAmsGrad {
 public:
  // Optimizes the given tensors (views stay owned by their modules and must outlive this);
  // state starts at m = v = v_max = 0, W = β1/(1−β1), k = 0.
  TdAmsGrad(std::vector<ParameterRef<T>> params, const OptimizerOptions& options);

  // One update of every tensor from its current gradient, exactly as
  // docs/model.md#optimizer-td-amsgrad:
  //   w = (d+ν)/(ν + Σ(g−m)²/(v+ε)) with m, v from before the step; βw = W/(W+w),
  //   1−βw = w/(W+w), W ← β1(W+w); m ← βw·m + (1−βw)·g; v ← β2·v + (1−β2)·g²;
  //   v_max ← max(λ·v_max, v); θ ← θ − lr/(1−β1^k)·m/(√v_max/√(1−β2^k) + ε).
  // Adam: βw = β1 and v_max = v. Gradients are left as they are.
  void step();
  // step() and zero_grad() in one pass: each gradient chunk is zeroed right after its update,
  // while it is still in cache. The same numbers as step() followed by zero_grad().
  void step_and_zero_grad();
  // Sets every gradient to zero.
  void zero_grad();

  const OptimizerOptions& options() const { return options_; }
  void set_lr(double lr) { options_.lr = lr; }
  const std::vector<ParameterRef<T>>& parameters() const { return params_; }

  // The full state, one entry per tensor in parameter order.
  std::vector<TensorOptimizerState<T>> state() const;
  // Restores a state from state(). InvalidArgument (nothing changed) when the tensor count,
  // a name or a size does not match.
  Status restore(const std::vector<TensorOptimizerState<T>>& state);

 private:
  struct Slot {
    std::vector<T> m, v, v_max;
    double big_w = 0;
    int64_t k = 0;
  };
  template <bool kZeroGrad>
  void step_tensor(const ParameterRef<T>& p, Slot& s);

  std::vector<ParameterRef<T>> params_;
  std::vector<Slot> slots_;
  OptimizerOptions options_;
};

}  // namespace phri
