// The paper's qualitative result on a small periodic dataset: with D and A the policy learns the
// robot's action; without D the action fed to dyn is the ones vector, whose MSE is the same
// number for every seed.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>

#include "engine/periodic_dataset.h"
#include "engine/step_allocations.h"
#include "phri/trainer.h"

namespace phri {
namespace {

TrainConfig small_config() {
  TrainConfig c;
  c.epochs = 12;
  c.batch = 8;
  c.lr = 3e-3;
  c.n_rc = 50;
  c.hidden = 16;
  c.history_dim = 8;
  return c;
}

SplitMetrics test_metrics(const Dataset& d, const std::string& condition, uint64_t seed) {
  Result<TrainOutcome> out = train(d, small_config(), *parse_flags(condition), seed, TrainHooks{});
  EXPECT_TRUE(out.ok()) << out.status().message();
  if (!out.ok()) return {};
  std::printf("%s seed %llu: test action_mse %.4f policy_mse %.4f obs_mse %.4f\n",
              condition.c_str(), static_cast<unsigned long long>(seed), out->test.action_mse,
              out->test.policy_mse, out->test.obs_mse);
  return out->test;
}

TEST(TrainerSlow, WithDAndATheActionIsLearned) {
  const Dataset d = testing::periodic_dataset(16, 4, 4, 60, 21);
  const SplitMetrics no_d_1 = test_metrics(d, "-D+A+C", 1);
  const SplitMetrics no_d_2 = test_metrics(d, "-D-A-C", 2);
  EXPECT_EQ(no_d_1.action_mse, no_d_2.action_mse);  // ones against a_t, whatever the seed
  for (const char* condition : {"+D+A+C", "+D+A-C"}) {
    for (uint64_t seed : {1, 2}) {
      const SplitMetrics m = test_metrics(d, condition, seed);
      EXPECT_LT(m.action_mse, 0.2 * no_d_1.action_mse) << condition << " seed " << seed;
    }
  }
}

#ifdef PHRI_COUNT_ALLOCATIONS
// The paper's sizes (N = 1000, H = 100, batch 44, obs 60): after its first step the step loop
// takes the same few blocks at every step (those of oneDNN's primitive execution, but for a
// thread's one-time blocks: testing::steady_allocations), with one thread and with two.
TEST(TrainerSlow, PaperSizeStepLoopAllocatesTheSameSmallCountAtEveryStep) {
  const Dataset d = testing::periodic_dataset(44, 0, 0, 25, 22, 60, 3);
  TrainConfig c = *preset_config("paper");
  c.epochs = 1;
  for (int threads : {1, 2}) {
    SCOPED_TRACE(threads);
    const std::vector<long> per_step = testing::step_allocations(d, c, threads);
    ASSERT_EQ(per_step.size(), 23u);
    EXPECT_TRUE(testing::steady_allocations(per_step, threads));
    EXPECT_LE(per_step[0], testing::kStepAllocationBound);
  }
}
#endif

}  // namespace
}  // namespace phri
