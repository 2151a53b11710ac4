// The fading-memory measures (docs/reservoir-memory.md) on hand-built reservoirs whose answers are
// known: a near-linear reservoir with an orthogonal recurrence remembers about N inputs, one
// without recurrence only the input just fed, a contracting one forgets its initial state and a
// unitary one never does; then the drawn reservoirs of reservoir_memory and its refusals.
#include "phri/reservoir_memory.h"

#include <gtest/gtest.h>

#include <Eigen/QR>
#include <cmath>
#include <complex>
#include <numeric>

#include "phri/reservoir.h"
#include "phri/rng.h"

namespace phri {
namespace {

using P = MemoryProtocol;

// A real reservoir of n neurons with γ = 1, b = 0, the input on neuron 0 and w_rc = radius·Q,
// Q a random orthogonal matrix: h_t = tanh(w_rcᵀh_{t−1} + e_0·u_t), linear for small inputs.
Reservoir orthogonal_reservoir(int n, double radius, uint64_t seed) {
  Rng rng(seed);
  MatrixD g(n, n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) g(i, j) = rng.normal();
  }
  const MatrixD q = Eigen::HouseholderQR<MatrixD>(g).householderQ();
  std::vector<SparseEntry> w_rc;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) w_rc.push_back({i, j, cfloat(float(radius * q(i, j)), 0.0f)});
  }
  Result<Reservoir> r =
      Reservoir::from_parameters(n, 1, false, {{0, 0, cfloat(1.0f, 0.0f)}}, w_rc,
                                 std::vector<cfloat>(n), std::vector<cfloat>(n, 1));
  EXPECT_TRUE(r.ok()) << r.status().message();
  return *r;
}

TEST(ReservoirMemory, OrthogonalLinearReservoirRemembersAboutNInputs) {
  const int n = 10;
  const Reservoir reservoir = orthogonal_reservoir(n, 0.8, 3);
  Rng inputs(11);
  Result<MemoryCapacity> mc = memory_capacity(reservoir, inputs);
  ASSERT_TRUE(mc.ok()) << mc.status().message();
  ASSERT_EQ(mc->r2.size(), size_t(P::kMaxDelay));
  EXPECT_NEAR(mc->capacity, n, 0.05 * n);
  EXPECT_GT(mc->r2[0], 0.9);  // the input just fed is read back, mixed with the past
  EXPECT_NEAR(std::accumulate(mc->r2.begin(), mc->r2.end(), 0.0), mc->capacity, 1e-9);
  EXPECT_NEAR(linearized_radius(reservoir), 0.8, 1e-5);
}

TEST(ReservoirMemory, WithoutRecurrenceOnlyTheInputJustFedIsRemembered) {
  const int n = 8;
  std::vector<SparseEntry> w_in;
  for (int j = 0; j < n; ++j) w_in.push_back({0, j, cfloat(0.5f + 0.1f * j, 0.0f)});
  Result<Reservoir> r = Reservoir::from_parameters(n, 1, false, w_in, {}, std::vector<cfloat>(n),
                                                   std::vector<cfloat>(n, 1));
  ASSERT_TRUE(r.ok());
  Rng inputs(5);
  Result<MemoryCapacity> mc = memory_capacity(*r, inputs);
  ASSERT_TRUE(mc.ok());
  EXPECT_GT(mc->r2[0], 0.999);
  for (int k = 1; k < P::kMaxDelay; ++k) EXPECT_LT(mc->r2[k], 0.01) << "delay " << k + 1;
  // What is left is the bias of a squared correlation, about 1/kTestSteps per delay.
  EXPECT_LT(mc->capacity - mc->r2[0], 0.2);
  EXPECT_EQ(linearized_radius(*r), 0.0);
}

TEST(ReservoirMemory, ContractingReservoirForgetsItsInitialState) {
  ReservoirKnobs knobs;
  knobs.radius = 0.5;
  Rng rng(2);
  const Reservoir reservoir = Reservoir::create(60, 1, false, rng, true, knobs);
  EXPECT_LT(linearized_radius(reservoir), 1.0);
  Rng echo(9);
  Result<EchoState> e = echo_state(reservoir, echo);
  ASSERT_TRUE(e.ok());
  ASSERT_EQ(e->distance.size(), size_t(P::kEchoSteps + 1));
  EXPECT_GT(e->distance[0], 1.0);
  ASSERT_TRUE(e->steps.has_value());
  EXPECT_LT(e->distance[*e->steps], P::kEchoThreshold * e->distance[0]);
  EXPECT_GE(e->distance[*e->steps - 1], P::kEchoThreshold * e->distance[0]);
  EXPECT_LT(e->distance.back(), e->distance[0]);
}

TEST(ReservoirMemory, UnitaryReservoirNeverForgets) {
  // No recurrence and |1 − γ| = 1: the difference of two states turns by arg(1 − γ) each step
  // and keeps its length.
  const int n = 6;
  std::vector<cfloat> gamma;
  for (int j = 0; j < n; ++j) {
    const std::complex<double> turn = std::polar(1.0, 0.3 + 0.2 * j);
    gamma.emplace_back(float(1.0 - turn.real()), float(-turn.imag()));
  }
  Result<Reservoir> r = Reservoir::from_parameters(n, 1, true, {{0, 2, cfloat(1.0f, 0.5f)}}, {},
                                                   std::vector<cfloat>(n), gamma);
  ASSERT_TRUE(r.ok());
  Rng echo(4);
  Result<EchoState> e = echo_state(*r, echo);
  ASSERT_TRUE(e.ok());
  EXPECT_FALSE(e->steps.has_value());
  EXPECT_NEAR(e->distance.back(), e->distance[0], 1e-2 * e->distance[0]);  // float rounding
  EXPECT_NEAR(linearized_radius(*r), 1.0, 1e-6);
}

TEST(ReservoirMemory, DrawnReservoirsGiveEveryMeasure) {
  for (bool complex : {false, true}) {
    ReservoirMemoryOptions o;
    o.n = 40;
    o.complex = complex;
    o.seed = 1;
    Result<ReservoirMemory> m = reservoir_memory(o);
    ASSERT_TRUE(m.ok()) << m.status().message();
    EXPECT_EQ(m->memory.r2.size(), size_t(P::kMaxDelay));
    EXPECT_GT(m->memory.capacity, 0.5);
    EXPECT_LE(m->memory.capacity, 2 * o.n + 1);
    EXPECT_EQ(m->echo.distance.size(), size_t(P::kEchoSteps + 1));
    EXPECT_GT(m->linear_radius, 0.0);
    Result<ReservoirMemory> again = reservoir_memory(o);
    ASSERT_TRUE(again.ok());
    EXPECT_EQ(again->memory.r2, m->memory.r2);  // a pure function of its options
    EXPECT_EQ(again->echo.distance, m->echo.distance);
  }
}

TEST(ReservoirMemory, RefusesOptionsAndReservoirsOutOfRange) {
  ReservoirMemoryOptions o;
  o.n = 0;
  EXPECT_EQ(reservoir_memory(o).status().field(), "n");
  o.n = P::kMaxNeurons + 1;
  EXPECT_EQ(reservoir_memory(o).status().field(), "n");
  // The knobs are checked by the callers against the config keys' ranges (the route's and the
  // CLI's refusals are tested in tests/server/reservoir_api_test.cc).
  Rng rng(0);
  const Reservoir two_inputs = Reservoir::create(10, 2, true, rng);
  Rng inputs(1);
  EXPECT_EQ(memory_capacity(two_inputs, inputs).status().field(), "inputs");
  EXPECT_EQ(echo_state(two_inputs, inputs).status().field(), "inputs");
}

}  // namespace
}  // namespace phri
