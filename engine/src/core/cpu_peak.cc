#include "phri/cpu_peak.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <chrono>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace phri {
namespace {

using Clock = std::chrono::steady_clock;
constexpr int kChains = 12;  // independent accumulators: more than FMA latency × ports
constexpr long kIterations = 1L << 16;

// One probe: a function that runs kIterations rounds of kChains vector instructions and
// returns a value that depends on all of them (so nothing is optimized away), and the flop
// count of one round.
struct Probe {
  double (*run)(float seed);
  double flop_per_round;
};

#if defined(__x86_64__)
// The sum of every lane of the accumulators.
__attribute__((target("avx512f"))) double lane_sum(const __m512 (&acc)[kChains]) {
  alignas(64) float lanes[16];
  double total = 0;
  for (const __m512& v : acc) {
    _mm512_store_ps(lanes, v);
    for (float x : lanes) total += x;
  }
  return total;
}

__attribute__((target("avx512f"))) double fma_avx512(float seed) {
  __m512 acc[kChains];
  for (int k = 0; k < kChains; ++k) acc[k] = _mm512_set1_ps(seed + static_cast<float>(k));
  const __m512 m = _mm512_set1_ps(0.999999f), a = _mm512_set1_ps(1e-7f);
  for (long i = 0; i < kIterations; ++i) {
#pragma GCC unroll 12
    for (int k = 0; k < kChains; ++k) acc[k] = _mm512_fmadd_ps(acc[k], m, a);
  }
  return lane_sum(acc);
}

__attribute__((target("avx2,fma"))) double fma_avx2(float seed) {
  __m256 acc[kChains];
  for (int k = 0; k < kChains; ++k) acc[k] = _mm256_set1_ps(seed + static_cast<float>(k));
  const __m256 m = _mm256_set1_ps(0.999999f), a = _mm256_set1_ps(1e-7f);
  for (long i = 0; i < kIterations; ++i) {
#pragma GCC unroll 12
    for (int k = 0; k < kChains; ++k) acc[k] = _mm256_fmadd_ps(acc[k], m, a);
  }
  __m256 sum = acc[0];
  for (int k = 1; k < kChains; ++k) sum = _mm256_add_ps(sum, acc[k]);
  alignas(32) float lanes[8];
  _mm256_store_ps(lanes, sum);
  double total = 0;
  for (float x : lanes) total += x;
  return total;
}

__attribute__((target("avx512f,avx512bf16"))) double dot_bf16(float seed) {
  __m512 acc[kChains];
  for (int k = 0; k < kChains; ++k) acc[k] = _mm512_set1_ps(seed + static_cast<float>(k));
  const __m512 x = _mm512_set1_ps(1e-3f);
  const __m512bh a = _mm512_cvtne2ps_pbh(x, x), b = _mm512_cvtne2ps_pbh(x, x);
  for (long i = 0; i < kIterations; ++i) {
#pragma GCC unroll 12
    for (int k = 0; k < kChains; ++k) acc[k] = _mm512_dpbf16_ps(acc[k], a, b);
  }
  return lane_sum(acc);
}
#endif

// Scalar chains, for CPUs without the vector extensions above.
double fma_scalar(float seed) {
  float acc[kChains];
  for (int k = 0; k < kChains; ++k) acc[k] = seed + static_cast<float>(k);
  for (long i = 0; i < kIterations; ++i) {
#pragma GCC unroll 12
    for (int k = 0; k < kChains; ++k) acc[k] = acc[k] * 0.999999f + 1e-7f;
  }
  double total = 0;
  for (float x : acc) total += x;
  return total;
}

// Aggregate GFLOP/s of `threads` copies of the probe running at once for about `seconds`.
double measure(const Probe& probe, int threads, double seconds) {
  std::atomic<long> rounds{0};
  std::atomic<double> sink{0};
  tbb::task_arena arena(threads);
  const auto start = Clock::now();
  arena.execute([&] {
    tbb::parallel_for(0, threads, [&](int t) {
      long mine = 0;
      double value = 0;
      const auto begin = Clock::now();
      do {
        value += probe.run(static_cast<float>(t));
        ++mine;
      } while (std::chrono::duration<double>(Clock::now() - begin).count() < seconds);
      rounds += mine;
      sink = sink.load() + value;
    });
  });
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  return probe.flop_per_round * static_cast<double>(kIterations) *
         static_cast<double>(rounds.load()) / elapsed / 1e9;
}

}  // namespace

CpuPeak measure_cpu_peak(int threads, double seconds) {
  CpuPeak peak;
  Probe fp32{fma_scalar, 2.0 * kChains};
  peak.fp32_isa = "scalar";
#if defined(__x86_64__)
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f")) {
    fp32 = {fma_avx512, 2.0 * 16 * kChains};
    peak.fp32_isa = "avx512";
  } else if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) {
    fp32 = {fma_avx2, 2.0 * 8 * kChains};
    peak.fp32_isa = "avx2";
  }
  peak.has_bf16 = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bf16");
  // vdpbf16ps: 16 lanes, each two products added to its fp32 accumulator.
  if (peak.has_bf16) peak.bf16_gflops = measure({dot_bf16, 4.0 * 16 * kChains}, threads, seconds);
#endif
  peak.fp32_gflops = measure(fp32, threads, seconds);
  return peak;
}

}  // namespace phri
