// The core's arithmetic limits, measured (docs/performance.md#peaks): fused multiply-adds on
// the widest vector registers this CPU has, and bf16 dot products (fp32 accumulation) where
// it has them, in twelve independent dependency chains so that latency does not bound the rate.
// The numbers every efficiency in phri bench is stated against.
#pragma once

#include <string>

namespace phri {

struct CpuPeak {
  std::string fp32_isa;    // "avx512", "avx2" or "scalar": the registers the fp32 probe used
  double fp32_gflops = 0;  // aggregate over the threads that ran at once
  bool has_bf16 = false;   // AVX512-BF16 (vdpbf16ps) present
  double bf16_gflops = 0;  // 0 without bf16
};

// Runs each probe on `threads` threads at once for about `seconds` each (threads >= 1,
// seconds > 0; the caller checks).
CpuPeak measure_cpu_peak(int threads, double seconds);

}  // namespace phri
