// FCN forward + backward at the model's largest layer (feat_s / feat_a: B = 44, in = N = 1000,
// H = 100, out = history_dim = 16), in float, against a plain Eigen GEMM of the first layer's
// shape for the machine's reference rate.
#include <benchmark/benchmark.h>

#include "phri/fcn.h"

namespace phri {
namespace {

constexpr Index kBatch = 44, kIn = 1000, kHidden = 100, kOut = 16;

MatrixF uniform(Index rows, Index cols, Rng& rng) {
  MatrixF m(rows, cols);
  for (Index i = 0; i < m.size(); ++i) m.data()[i] = float(rng.uniform(-1, 1));
  return m;
}

// Multiply-adds ×2 of the weight GEMMs forward, their gradients, and the input gradients of
// layers 3 and 6 (layer 0's input is a reservoir state: no gradient).
double fcn_flops(bool with_input_grad) {
  const double layers = double(kIn) * kHidden + double(kHidden) * kHidden + double(kHidden) * kOut;
  double macs = 2 * layers * kBatch + (double(kHidden) * kHidden + double(kHidden) * kOut) * kBatch;
  if (with_input_grad) macs += double(kIn) * kHidden * kBatch;
  return 2 * macs;
}

void BM_FcnForwardBackward(benchmark::State& state) {
  const bool input_grad = state.range(0) != 0;
  Rng rng(1);
  Fcn<float> net(kIn, kHidden, kOut, rng);
  const MatrixF x = uniform(kBatch, kIn, rng), dy = uniform(kBatch, kOut, rng);
  MatrixF dx(kBatch, kIn);
  for (auto _ : state) {
    benchmark::DoNotOptimize(net.forward(x).data());
    if (input_grad)
      net.backward(dy, dx);
    else
      net.backward(dy);
    benchmark::ClobberMemory();
  }
  state.counters["GFLOPS"] = benchmark::Counter(fcn_flops(input_grad) * 1e-9,
                                                benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_FcnForwardBackward)->Arg(0)->Arg(1)->ArgName("input_grad");

void BM_FcnForward(benchmark::State& state) {
  Rng rng(1);
  Fcn<float> net(kIn, kHidden, kOut, rng);
  const MatrixF x = uniform(kBatch, kIn, rng);
  for (auto _ : state) benchmark::DoNotOptimize(net.forward(x).data());
  const double flops =
      2.0 * kBatch * (double(kIn) * kHidden + double(kHidden) * kHidden + double(kHidden) * kOut);
  state.counters["GFLOPS"] =
      benchmark::Counter(flops * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_FcnForward);

// The reference: y = x·Wᵀ at the first layer's shape, and the weight gradient dyᵀ·x.
void BM_EigenGemmReference(benchmark::State& state) {
  Rng rng(2);
  const MatrixF x = uniform(kBatch, kIn, rng), w = uniform(kHidden, kIn, rng);
  const MatrixF dy = uniform(kBatch, kHidden, rng);
  MatrixF y(kBatch, kHidden), dw(kHidden, kIn);
  for (auto _ : state) {
    y.noalias() = x * w.transpose();
    dw.noalias() = dy.transpose() * x;
    benchmark::ClobberMemory();
  }
  state.counters["GFLOPS"] = benchmark::Counter(4.0 * kBatch * kIn * kHidden * 1e-9,
                                                benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_EigenGemmReference);

}  // namespace
}  // namespace phri
