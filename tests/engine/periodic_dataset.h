// A tiny periodic pHRI-like dataset for trainer tests: a phase φ_t advancing at a per-trajectory
// rate; observations are noisy harmonics of φ, actions smooth functions of the same phase, so a
// model that estimates the state from o_t can predict a_t.
#pragma once

#include <cmath>
#include <string>

#include "phri/dataset.h"
#include "phri/rng.h"

namespace phri::testing {

inline Dataset periodic_dataset(int per_split_train, int per_split_val, int per_split_test,
                                int steps, uint64_t seed, int obs_dim = 4, int act_dim = 2) {
  Dataset d;
  d.name = "periodic";
  d.dt = 1.0 / 30.0;
  d.obs_dim = obs_dim;
  d.act_dim = act_dim;
  Rng rng(seed);
  const struct {
    const char* split;
    int count;
  } splits[3] = {{"train", per_split_train}, {"val", per_split_val}, {"test", per_split_test}};
  int index = 0;
  for (const auto& sp : splits) {
    for (int i = 0; i < sp.count; ++i, ++index) {
      Trajectory t;
      t.file = "traj_" + std::to_string(index) + ".csv";
      t.split = sp.split;
      const bool fast = index % 2 == 1;
      t.labels = {{"motion", index % 4 < 2 ? "rotation" : "swinging"},
                  {"arm", index % 3 == 0 ? "left" : "right"},
                  {"speed", fast ? "fast" : "slow"}};
      const double rate = (fast ? 0.45 : 0.25) * (1.0 + 0.1 * rng.uniform(-1, 1));
      double phase = rng.uniform(0, 2 * M_PI);
      t.obs = MatrixD(steps, obs_dim);
      t.act = MatrixD(steps, act_dim);
      for (int s = 0; s < steps; ++s) {
        for (int k = 0; k < obs_dim; ++k) {
          const double harmonic = 1 + k / 2;
          t.obs(s, k) = (k % 2 == 0 ? std::sin(harmonic * phase) : std::cos(harmonic * phase)) +
                        0.05 * rng.normal();
        }
        for (int k = 0; k < act_dim; ++k) {
          t.act(s, k) = 2.0 * std::cos(phase + 0.7 * k) + 0.5;
        }
        phase += rate;
      }
      d.trajectories.push_back(std::move(t));
    }
  }
  d.normalization = *compute_normalization(d);
  return d;
}

}  // namespace phri::testing
