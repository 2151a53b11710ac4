// The engine's random number generator: xoshiro256** seeded by splitmix64, with its own
// uniform and normal transforms so that every number follows from the seed on any platform
// and standard library. Not thread-safe: give each thread or module its own Rng.
#pragma once

#include <array>
#include <cstdint>

namespace phri {

class Rng {
 public:
  explicit Rng(uint64_t seed = 0);

  // Next raw 64-bit value.
  uint64_t next();
  // Uniform in [0, 1) with 53 random bits.
  double uniform();
  // Uniform in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Uniform integer in [0, n); n > 0. Unbiased (rejection).
  uint64_t below(uint64_t n);
  // Standard normal (Box-Muller, both values used in turn).
  double normal();
  // An independent stream derived from this one's seed and a stream id (does not advance this).
  Rng split(uint64_t stream) const;

  // Full state, for checkpoint/resume; restore gives back exactly the same sequence.
  struct State {
    std::array<uint64_t, 4> s;
    uint64_t seed;
    bool has_spare;
    double spare;
  };
  State state() const { return {s_, seed_, has_spare_, spare_}; }
  void restore(const State& st);

 private:
  std::array<uint64_t, 4> s_{};
  uint64_t seed_ = 0;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace phri
