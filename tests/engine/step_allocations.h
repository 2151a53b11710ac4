// Heap blocks taken by each optimizer step of a job's first epoch after its first step (the
// step loop sizes its buffers there), counted by allocation_counter.h. Include in one file of
// an executable only, as that header.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

#include "engine/allocation_counter.h"
#include "phri/trainer.h"

#ifdef PHRI_COUNT_ALLOCATIONS
namespace phri::testing {

// Allocations per step for steps 2 … of epoch 1 (the job must succeed; at most 4096 steps).
inline std::vector<long> step_allocations(const Dataset& d, const TrainConfig& c, int threads) {
  std::vector<long> per_step;
  per_step.reserve(4096);  // so that counting allocates nothing itself
  long last = -1;
  TrainHooks hooks;
  hooks.threads = threads;
  hooks.on_progress = [&](int epoch, long step, long, double) {
    if (epoch != 1) return;
    const long now = g_allocations.load();
    if (step > 1 && per_step.size() < per_step.capacity()) per_step.push_back(now - last);
    last = now;
  };
  if (!train(d, c, Flags{}, 1, hooks).ok()) return {};
  return per_step;
}

// Checks that after its first step no step allocates more than the lowest count plus a thread's
// one-time blocks: a thread that runs its first product (with two threads, the TBB worker's
// first task may come at any step) takes a block of the OpenMP runtime once; beyond those,
// every step takes the same count, so nothing grows or is resized.
inline ::testing::AssertionResult steady_allocations(const std::vector<long>& per_step,
                                                     int threads) {
  if (per_step.empty()) return ::testing::AssertionFailure() << "no step counted";
  long lowest = per_step[0], excess = 0;
  for (long n : per_step) lowest = std::min(lowest, n);
  for (long n : per_step) excess += n - lowest;
  if (excess > threads) {
    auto failure = ::testing::AssertionFailure() << "steps above the lowest count " << lowest
                                                 << " by " << excess << " blocks in all:";
    for (long n : per_step) failure << ' ' << n;
    return failure;
  }
  return ::testing::AssertionSuccess();
}

// The bound on one step's allocations: since the products moved to oneDNN, its primitive
// execution takes a few blocks for its argument list per product (phri/matmul.h): 24 Linear
// layers, at most three products each a step, at most 8 blocks each.
inline constexpr long kStepAllocationBound = 24 * 3 * 8;

}  // namespace phri::testing
#endif
