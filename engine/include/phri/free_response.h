// The free-response analysis of a reservoir (docs/model.md#reservoirs, paper Fig. sim_crc): with b
// = 0, drive one reservoir with inputs U[-1,1] for 100 steps, then with zero input for 400 more,
// and look at how Re(h) behaves. A real RC decays to ~0; a CRC keeps oscillating at its natural
// frequencies. free_response is a pure function of its options, safe to call from several threads
// at once.
#pragma once

#include <cstdint>
#include <vector>

#include "phri/reservoir.h"
#include "phri/status.h"
#include "phri/tensor.h"

namespace phri {

struct FreeResponseOptions {
  int n = 1000;             // neurons, 1 … FreeResponse::kMaxNeurons
  int inputs = 3;           // input dimension, 1 … FreeResponse::kMaxInputs
  bool complex = true;      // CRC (else real RC)
  uint64_t seed = 0;        // the reservoir is Reservoir::create(n, inputs, complex, Rng(seed),
                            // zero_bias); the inputs come from Rng(seed).split(1)
  int sample_neurons = 16;  // traces kept, ≥ 1 (at most n are kept)
  ReservoirKnobs knobs;     // radius, leak and phase of the drawn reservoir
};

struct FreeResponse {
  static constexpr int kInputSteps = 100;  // steps [0, 100): inputs U[-1,1]
  static constexpr int kFreeSteps = 400;   // steps [100, 500): zero input
  static constexpr int kSteps = kInputSteps + kFreeSteps;
  static constexpr int kMaxNeurons = 2000;
  static constexpr int kMaxInputs = 64;

  // Indices of the sampled neurons: evenly spaced, floor(i·n / sample) for i < sample.
  std::vector<int> neurons;
  // Re(h_t) of the sampled neurons [kSteps, neurons.size()]; row t is the state after the
  // update with input u_t (h_t = rc(u_t, h_{t-1}), h_{-1} = 0).
  MatrixF traces;
  // Both spectra share one grid: f_k = k / kFreeSteps cycles per step, k = 0 … kFreeSteps/2.
  std::vector<double> frequencies;
  // FFT magnitude spectra |X_k| / L of Re(h) over a window of L steps, averaged over all n
  // neurons. Each neuron's window mean is removed first (so the k = 0 bin is 0 and the peaks
  // are oscillations, not offsets); no taper. The input window (L = 100) is zero-padded to 400
  // points, which samples its spectrum on the free window's grid. A sinusoid of amplitude A at
  // a grid frequency shows as a peak of A/2.
  std::vector<double> spectrum_input;  // steps [0, 100)
  std::vector<double> spectrum_free;   // steps [100, 500)
  // RMS of Re(h) over all neurons and the steps [0, 100), and [400, 500).
  double rms_input = 0;
  double rms_free = 0;
  double ratio = 0;  // rms_free / rms_input (0 when rms_input is 0)
  // The largest local maxima of spectrum_free (k ≥ 1; k = kFreeSteps/2 counts when above its
  // neighbour), at most 5, in cycles per step, largest first. Only peaks of at least 10% of the
  // largest one count, and none at all when the largest is below 1e-6 (nothing oscillates).
  std::vector<double> dominant_frequencies;
};

// Runs the protocol. InvalidArgument (with the option's name as field) when an option is out
// of range.
Result<FreeResponse> free_response(const FreeResponseOptions& options);

}  // namespace phri
