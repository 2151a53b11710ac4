// Fading-memory measures of a reservoir (docs/reservoir-memory.md): Jaeger's linear memory
// capacity, the echo-state test (two initial states, one input) and the largest modulus of the
// update linearized at the origin. Each runs the reservoir's own update (Reservoir::step) on a
// batch of one with a single input. Pure functions of their arguments, safe to call from several
// threads at once.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "phri/reservoir.h"
#include "phri/rng.h"
#include "phri/status.h"

namespace phri {

// The fixed protocol of the measures (docs/reservoir-memory.md#protocol).
struct MemoryProtocol {
  static constexpr double kInputScale = 0.1;  // u_t = 0.1·uniform(−1, 1), i.i.d.
  static constexpr int kWashout = 1000;       // steps run from h = 0 and not scored
  static constexpr int kTrainSteps = 6000;    // steps the ridge readouts are fitted on
  static constexpr int kTestSteps = 2000;     // steps r²_k is scored on, after the training ones
  static constexpr int kMaxDelay = 200;       // K: delays k = 1 … K
  static constexpr double kRidge = 1e-6;      // λ, relative to the Gram's mean diagonal
  static constexpr int kEchoSteps = 20000;    // steps of the echo-state test
  static constexpr double kEchoThreshold = 1e-6;  // of the starting distance
  static constexpr int kMaxNeurons = 1000;        // the largest n reservoir_memory accepts
};

struct MemoryCapacity {
  // r2[k − 1] = r²_k, k = 1 … K: the squared correlation, over the test steps, between u_{t−k+1}
  // and its ridge readout from Re(h_t) (and Im(h_t) for a complex reservoir), h_t being the
  // state after the update with u_t. Delay 1 is the input just fed.
  std::vector<double> r2;
  double capacity = 0;  // MC = Σ_k r²_k
};

// Drives `reservoir` (input_dim() == 1, else InvalidArgument with field "inputs") from h = 0 with
// kWashout + kTrainSteps + kTestSteps inputs kInputScale·uniform(−1, 1) drawn from `inputs`, and
// scores the K readouts. A state that is not finite gives FailedPrecondition.
Result<MemoryCapacity> memory_capacity(const Reservoir& reservoir, Rng& inputs);

struct EchoState {
  // distance[t] = ‖h_t − h'_t‖ (Euclidean over the real and imaginary parts of every neuron)
  // for t = 0 … kEchoSteps; distance[0] is that of the two initial states.
  std::vector<double> distance;
  // The first t ≥ 1 with distance[t] < kEchoThreshold·distance[0], or none within the run.
  std::optional<int> steps;
};

// Runs two copies of `reservoir` (input_dim() == 1, else InvalidArgument with field "inputs")
// on the same kEchoSteps inputs kInputScale·uniform(−1, 1) from `rng`: one from h = 0, the other
// from h' whose real (and, for CRC, imaginary) parts are uniform(−1, 1), drawn from `rng` first.
Result<EchoState> echo_state(const Reservoir& reservoir, Rng& rng);

// The spectral radius of the update's Jacobian at h = 0, u = 0 when b = 0: with act'(0) = 1
// (tanh, and the phase-amplitude tanh, which is x + O(|x|³)), J = diag(1 − γ) + diag(γ)·w_rcᵀ,
// complex for CRC. The bias is ignored (the origin is a fixed point only when b = 0).
double linearized_radius(const Reservoir& reservoir);

struct ReservoirMemoryOptions {
  int n = 1000;         // neurons, 1 … MemoryProtocol::kMaxNeurons
  bool complex = true;  // CRC (else real RC)
  uint64_t seed = 0;    // the reservoir is Reservoir::create(n, 1, complex, Rng(seed), zero_bias)
  ReservoirKnobs knobs;
};

struct ReservoirMemory {
  MemoryCapacity memory;  // inputs from Rng(seed).split(1)
  EchoState echo;         // the second state and inputs from Rng(seed).split(2)
  double linear_radius = 0;
};

// The three measures of the reservoir that options draws (one input, b = 0). InvalidArgument
// with the field "n" when n is out of range; the knobs must be in the config keys' ranges
// (docs/model.md), which the callers check.
Result<ReservoirMemory> reservoir_memory(const ReservoirMemoryOptions& options);

}  // namespace phri
