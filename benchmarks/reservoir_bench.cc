// One batched reservoir update at the paper's size (B = 44 trajectories, N = 1000, n_in = 3),
// the hot path of training (called twice per optimizer step), and reservoir creation.
#include <benchmark/benchmark.h>

#include "phri/reservoir.h"

namespace phri {
namespace {

void BM_ReservoirStep(benchmark::State& bench, bool complex) {
  const int batch = 44, n = 1000, n_in = 3;
  Rng rng(0);
  const Reservoir reservoir = Reservoir::create(n, n_in, complex, rng);
  MatrixF u(batch, n_in);
  Rng inputs(1);
  for (Index b = 0; b < batch; ++b) {
    for (Index i = 0; i < n_in; ++i) u(b, i) = static_cast<float>(inputs.uniform(-1.0, 1.0));
  }
  ReservoirState state;
  state.reset(batch, n);
  reservoir.step(u, state);  // sizes the work space
  for (auto _ : bench) {
    reservoir.step(u, state);
    benchmark::DoNotOptimize(state.re.data());
  }
  bench.SetItemsProcessed(bench.iterations() * batch * n);  // neuron updates
}
BENCHMARK_CAPTURE(BM_ReservoirStep, real, false)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_ReservoirStep, complex, true)->Unit(benchmark::kMicrosecond);

void BM_ReservoirCreate(benchmark::State& bench, bool complex) {
  uint64_t seed = 0;
  for (auto _ : bench) {
    Rng rng(seed++);
    const Reservoir reservoir = Reservoir::create(1000, 3, complex, rng);
    benchmark::DoNotOptimize(reservoir.w_rc().data());
  }
}
BENCHMARK_CAPTURE(BM_ReservoirCreate, real, false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ReservoirCreate, complex, true)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace phri
