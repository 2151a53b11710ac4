// One optimizer step over a 100×1000 float tensor (the size of feat_s.0.weight), td-AmsGrad
// and Adam. Bytes counted: θ, g, m, v, v_max read and θ, m, v, v_max written.
#include <benchmark/benchmark.h>

#include <vector>

#include "phri/rng.h"
#include "phri/td_amsgrad.h"

namespace phri {
namespace {

void BM_OptimizerStep(benchmark::State& state) {
  const bool adam = state.range(0) != 0;
  const Index n = 100 * 1000;
  std::vector<float> value(n), grad(n);
  Rng rng(1);
  for (Index i = 0; i < n; ++i) {
    value[i] = float(rng.uniform(-1, 1));
    grad[i] = float(rng.uniform(-1e-2, 1e-2));
  }
  OptimizerOptions o;
  o.kind = adam ? OptimizerOptions::Kind::kAdam : OptimizerOptions::Kind::kTdAmsGrad;
  TdAmsGrad<float> opt({{"w", value.data(), grad.data(), n, {100, 1000}}}, o);
  for (auto _ : state) {
    opt.step();
    benchmark::ClobberMemory();
  }
  state.SetBytesProcessed(int64_t(state.iterations()) * n * 9 * int64_t(sizeof(float)));
  state.SetItemsProcessed(int64_t(state.iterations()) * n);
}
BENCHMARK(BM_OptimizerStep)->Arg(0)->Arg(1)->ArgName("adam");

}  // namespace
}  // namespace phri
