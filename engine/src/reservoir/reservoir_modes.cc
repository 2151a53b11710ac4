#include "phri/reservoir_modes.h"

#include <algorithm>
#include <cmath>
#include <complex>

namespace phri {

NeuronModes neuron_modes(const Reservoir& reservoir) {
  NeuronModes out;
  out.frequency.reserve(reservoir.gamma().size());
  out.decay.reserve(reservoir.gamma().size());
  for (const cfloat& g : reservoir.gamma()) {
    const std::complex<double> keep = 1.0 - std::complex<double>(g.real(), g.imag());
    out.frequency.push_back(std::abs(std::arg(keep)) / (2 * M_PI));
    out.decay.push_back(std::abs(keep));
  }
  return out;
}

Histogram histogram(const std::vector<double>& values, double lo, double hi, int bins) {
  Histogram h;
  h.counts.assign(bins, 0);
  for (int i = 0; i <= bins; ++i) h.edges.push_back(lo + (hi - lo) * i / bins);
  for (double v : values) {
    if (!(v >= lo && v <= hi)) continue;
    const int i = std::min(bins - 1, static_cast<int>((v - lo) / (hi - lo) * bins));
    ++h.counts[i];
  }
  return h;
}

}  // namespace phri
