// The linear modes of a reservoir's neurons (docs/model.md#reservoir-frequencies): without
// input, neuron j's state turns by arg(1 − γ_j) and shrinks by |1 − γ_j| each step, so its
// natural frequency is |arg(1 − γ_j)| / 2π cycles per step (0 for a real leak) and its decay
// per step |1 − γ_j|. Pure functions.
#pragma once

#include <vector>

#include "phri/reservoir.h"

namespace phri {

struct NeuronModes {
  std::vector<double> frequency;  // cycles per step, in [0, 0.5]
  std::vector<double> decay;      // |1 − γ| per step, in [0, 1)
};

// Per neuron, in neuron order.
NeuronModes neuron_modes(const Reservoir& reservoir);

struct Histogram {
  std::vector<double> edges;  // bins + 1 increasing edges
  std::vector<int> counts;    // bins; a value v counts in [edges[i], edges[i+1]), the last bin
                              // also holds v == edges.back(); values outside are left out
};

// bins ≥ 1 equal bins over [lo, hi] (hi > lo).
Histogram histogram(const std::vector<double>& values, double lo, double hi, int bins);

}  // namespace phri
