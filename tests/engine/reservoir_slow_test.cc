// Reservoir checks at the sizes that matter (N = 200 against a dense eigen-solve, N = 1000 as
// in the paper). Labelled slow: too slow for the sanitizer run, where Eigen's dense solvers
// and the N = 1000 creation take tens of seconds.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>

#include "engine/dense_reference.h"
#include "phri/reservoir.h"

namespace phri {
namespace {

using testing::dense_radius;
using testing::random_entries;

TEST(ReservoirSlow, SpectralRadiusIs09AgainstDenseSolveAtN200) {
  for (bool complex : {false, true}) {
    for (int seed = 0; seed < 5; ++seed) {
      Rng rng(seed);
      const Reservoir r = Reservoir::create(200, 3, complex, rng);
      const double radius = dense_radius(200, r.w_rc());
      EXPECT_NEAR(radius, 0.9, 0.9e-6) << "complex " << complex << " seed " << seed;
    }
  }
}

TEST(ReservoirSlow, ComponentRadiusEqualsDenseRadius) {
  // Random sparse matrices (a giant component, many small ones, self loops), complex and real.
  for (int seed = 0; seed < 12; ++seed) {
    Rng rng(100 + seed);
    const int n = 150;
    // Mean degrees 1.8 to 4.5. (Much sparser patterns are nearly nilpotent, where the dense
    // solve itself is off by ~eps^(1/k) on Jordan chains of length k; SpectralRadiusOfSmallCases
    // checks exact zeros instead.)
    const double p = (seed % 4 + 2) * 0.006;
    const std::vector<SparseEntry> entries = random_entries(rng, n, p, seed % 2 == 1);
    const double expected = dense_radius(n, entries);
    EXPECT_NEAR(spectral_radius(n, entries), expected, 1e-9 * std::max(1.0, expected))
        << "seed " << seed;
  }
}

// Whether the input row of an n_in = 1 reservoir drawn from seed is empty before the dead-input
// guard: the first n uniforms of the documented order (reservoir.h) all miss p. (Values are
// drawn only after a hit, so an empty row consumed nothing else.)
bool input_row_empty(int n, uint64_t seed) {
  const double p = std::pow(n, -0.9);
  Rng rng(seed);
  for (int j = 0; j < n; ++j) {
    if (rng.uniform() < p) return false;
  }
  return true;
}

TEST(ReservoirSlow, PaperSizeWithOneInputIsGuardedAndFast) {
  // At N = 1000 and n_in = 1 about one seed in eight ((1 − 1000^-0.9)^1000 ≈ 0.135) would
  // otherwise never see its input. Creating such a seed checks the guard at the paper's size
  // and times a creation (which includes the per-component eigenvalue solve).
  int seed = 0;
  while (seed < 100 && !input_row_empty(1000, seed)) ++seed;
  ASSERT_LT(seed, 100);
  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t c0 = std::clock();
  Rng rng(seed);
  const Reservoir r = Reservoir::create(1000, 1, true, rng);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("N=1000 CRC created in %.3f s wall, %.3f s CPU (%zu w_rc non-zeros)\n", seconds,
              double(std::clock() - c0) / CLOCKS_PER_SEC, r.w_rc().size());
  ASSERT_EQ(r.w_in().size(), 1u);
  EXPECT_NEAR(spectral_radius(1000, r.w_rc()), 0.9, 1e-6);
  // A loose bound that also holds in a sanitizer build; BM_ReservoirCreate measures it.
  EXPECT_LT(seconds, 60.0);
}

}  // namespace
}  // namespace phri
