#include "phri/trainer.h"

#include <gtest/gtest.h>

#include <vector>

#include <atomic>
#include <cstdlib>
#include <filesystem>

#include "engine/periodic_dataset.h"
#include "engine/step_allocations.h"
#include "phri/checkpoint.h"
#include "phri/resume_state.h"
#include "scratch_dir.h"

namespace phri {
namespace {

using phri::testing::periodic_dataset;

TrainConfig tiny_config(int epochs) {
  TrainConfig c;
  c.epochs = epochs;
  c.batch = 4;
  c.lr = 3e-3;
  c.n_rc = 30;
  c.hidden = 8;
  c.history_dim = 4;
  return c;
}

void expect_same_metrics(const SplitMetrics& a, const SplitMetrics& b) {
  EXPECT_EQ(a.obs_mse, b.obs_mse);
  EXPECT_EQ(a.action_mse, b.action_mse);
  EXPECT_EQ(a.policy_mse, b.policy_mse);
  EXPECT_EQ(a.rollout_obs_mse, b.rollout_obs_mse);
  EXPECT_EQ(a.dyn_rollout_obs_mse, b.dyn_rollout_obs_mse);
}

// The two safetensors files hold the same tensors, byte for byte.
void expect_same_tensors(const std::string& a, const std::string& b) {
  Result<SafetensorsFile> fa = read_safetensors(a);
  Result<SafetensorsFile> fb = read_safetensors(b);
  ASSERT_TRUE(fa.ok() && fb.ok());
  ASSERT_EQ(fa->tensors.size(), fb->tensors.size());
  for (size_t i = 0; i < fa->tensors.size(); ++i) {
    EXPECT_EQ(fa->tensors[i].name, fb->tensors[i].name);
    EXPECT_EQ(fa->tensors[i].bytes, fb->tensors[i].bytes) << fa->tensors[i].name;
  }
}

void expect_same_outcome(const TrainOutcome& a, const TrainOutcome& b) {
  ASSERT_EQ(a.epochs.size(), b.epochs.size());
  for (size_t e = 0; e < a.epochs.size(); ++e) {
    EXPECT_EQ(a.epochs[e].epoch, b.epochs[e].epoch);
    EXPECT_EQ(a.epochs[e].loss, b.epochs[e].loss) << "epoch " << e + 1;
    EXPECT_EQ(a.epochs[e].val_loss, b.epochs[e].val_loss) << "epoch " << e + 1;
    expect_same_metrics(a.epochs[e].val, b.epochs[e].val);
  }
  expect_same_metrics(a.test, b.test);
  EXPECT_EQ(a.best_epoch, b.best_epoch);
  expect_same_metrics(a.best_test, b.best_test);
  ASSERT_EQ(a.latents.size(), b.latents.size());
  for (size_t i = 0; i < a.latents.size(); ++i) EXPECT_EQ(a.latents[i].states, b.latents[i].states);
}

TEST(Trainer, RunsEpochsAndReportsEverySplit) {
  const Dataset d = periodic_dataset(8, 2, 3, 20, 1);
  long last_step = 0, steps_per_epoch = 0, calls = 0;
  int epochs_seen = 0;
  TrainHooks hooks;
  hooks.on_progress = [&](int epoch, long step, long per_epoch, double loss) {
    EXPECT_GE(epoch, 1);
    EXPECT_TRUE(std::isfinite(loss));
    last_step = step;
    steps_per_epoch = per_epoch;
    ++calls;
  };
  hooks.on_epoch = [&](const EpochRecord& r) { epochs_seen = r.epoch; };
  const testing::ScratchDir scratch("trainer-run");
  hooks.checkpoint_path = scratch.file("checkpoint.safetensors");
  Result<TrainOutcome> out = train(d, tiny_config(2), Flags{}, 3, hooks);
  ASSERT_TRUE(out.ok()) << out.status().message();
  ASSERT_EQ(out->epochs.size(), 2u);
  EXPECT_EQ(epochs_seen, 2);
  EXPECT_EQ(steps_per_epoch, 2 * 19);  // two batches of 4, 19 steps each
  EXPECT_EQ(last_step, steps_per_epoch);
  EXPECT_EQ(calls, 2 * steps_per_epoch);
  for (const EpochRecord& r : out->epochs) {
    EXPECT_TRUE(std::isfinite(r.loss));
    EXPECT_GT(r.val.obs_mse, 0);
    EXPECT_GT(r.val.action_mse, 0);
    EXPECT_GE(r.seconds, 0);
  }
  EXPECT_GT(out->test.policy_mse, 0);
  ASSERT_EQ(out->latents.size(), d.trajectories.size());
  for (size_t i = 0; i < out->latents.size(); ++i) {
    EXPECT_EQ(out->latents[i].trajectory, static_cast<int>(i));
    EXPECT_EQ(out->latents[i].split, d.trajectories[i].split);
    EXPECT_EQ(out->latents[i].labels, d.trajectories[i].labels);
    EXPECT_EQ(out->latents[i].states.rows(), 19);
    EXPECT_EQ(out->latents[i].states.cols(), 3);
  }
  Result<SafetensorsFile> ckpt = read_safetensors(hooks.checkpoint_path);
  ASSERT_TRUE(ckpt.ok());
  const nlohmann::json meta = nlohmann::json::parse(ckpt->metadata.at("config"));
  EXPECT_EQ(meta["flags"], "+D+A+C");
  EXPECT_EQ(meta["seed"], 3);
  EXPECT_EQ(meta["obs_dim"], 4);
  EXPECT_EQ(meta["n_rc"], 30);
  EXPECT_EQ(meta["normalization"]["act_std"].size(), 2u);

  const nlohmann::json j = metrics_json(to_json(tiny_config(2)), *out);
  EXPECT_EQ(j["epochs"].size(), 2u);
  EXPECT_EQ(j["epochs"][1]["epoch"], 2);
  EXPECT_TRUE(j["test"].contains("policy_mse"));
  const std::string csv = latent_csv(*out);
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "trajectory,split,arm,motion,speed,step,s0,s1,s2");
}

TEST(Trainer, OpenLoopValidationFollowsItsCadenceAndChangesNothingTrained) {
  const Dataset d = periodic_dataset(6, 2, 2, 70, 4);  // validation starts at t0 = 0 and 30
  TrainConfig every = tiny_config(5), sparse = tiny_config(5);
  every.val_open_loop_every = 1;
  sparse.val_open_loop_every = 2;
  const testing::ScratchDir scratch("trainer-cadence");
  TrainHooks a, b;
  a.checkpoint_path = scratch.file("every.safetensors");
  b.checkpoint_path = scratch.file("sparse.safetensors");
  Result<TrainOutcome> full = train(d, every, Flags{}, 2, a);
  Result<TrainOutcome> thin = train(d, sparse, Flags{}, 2, b);
  ASSERT_TRUE(full.ok() && thin.ok());
  ASSERT_EQ(thin->epochs.size(), 5u);
  for (size_t e = 0; e < 5; ++e) {
    SCOPED_TRACE(e + 1);
    const SplitMetrics& f = full->epochs[e].val;
    const SplitMetrics& t = thin->epochs[e].val;
    EXPECT_EQ(thin->epochs[e].loss, full->epochs[e].loss);
    EXPECT_EQ(t.obs_mse, f.obs_mse);
    EXPECT_EQ(t.action_mse, f.action_mse);
    EXPECT_EQ(t.policy_mse, f.policy_mse);
    ASSERT_FALSE(f.rollout_obs_mse.empty());
    const bool measured = (e + 1) % 2 == 0 || e + 1 == 5;  // epochs 2, 4 and the last
    if (measured) {
      EXPECT_EQ(t.rollout_obs_mse, f.rollout_obs_mse);
      EXPECT_EQ(t.dyn_rollout_obs_mse, f.dyn_rollout_obs_mse);
    } else {
      EXPECT_TRUE(t.rollout_obs_mse.empty());
      EXPECT_TRUE(t.dyn_rollout_obs_mse.empty());
    }
  }
  expect_same_metrics(thin->test, full->test);
  expect_same_tensors(a.checkpoint_path, b.checkpoint_path);
}

// The best-validation checkpoint: the epoch with the lowest objective, its model's test metrics
// and tensors, the same as a job stopped at that epoch. (Seed and rate chosen so that the best
// epoch is not the last: the validation objective rises after epoch 2 here.)
TEST(Trainer, KeepsTheBestValidationEpochsModelBesideTheLast) {
  const Dataset d = periodic_dataset(4, 2, 2, 40, 5);
  TrainConfig config = tiny_config(5);
  config.lr = 3e-2;
  const testing::ScratchDir scratch("trainer-best");
  TrainHooks hooks;
  hooks.checkpoint_path = scratch.file("last.safetensors");
  hooks.best_checkpoint_path = scratch.file("best.safetensors");
  Result<TrainOutcome> out = train(d, config, Flags{}, 4, hooks);
  ASSERT_TRUE(out.ok()) << out.status().message();
  for (const EpochRecord& r : out->epochs) EXPECT_TRUE(std::isfinite(r.val_loss)) << r.epoch;
  EXPECT_EQ(out->best_epoch, best_epoch(out->epochs));
  ASSERT_LT(out->best_epoch, 5) << "the case needs a best epoch before the last";
  Result<SafetensorsFile> best = read_safetensors(hooks.best_checkpoint_path);
  Result<SafetensorsFile> last = read_safetensors(hooks.checkpoint_path);
  ASSERT_TRUE(best.ok() && last.ok());
  EXPECT_EQ(best->metadata.at("epoch"), std::to_string(out->best_epoch));
  EXPECT_EQ(last->metadata.at("epoch"), "5");

  // The same job stopped at the best epoch: its last checkpoint and test metrics are the best's.
  config.epochs = out->best_epoch;
  TrainHooks stopped;
  stopped.checkpoint_path = scratch.file("stopped.safetensors");
  Result<TrainOutcome> early = train(d, config, Flags{}, 4, stopped);
  ASSERT_TRUE(early.ok());
  expect_same_tensors(stopped.checkpoint_path, hooks.best_checkpoint_path);
  expect_same_metrics(early->test, out->best_test);
  EXPECT_EQ(early->best_epoch, out->best_epoch);
}

TEST(Trainer, BestEpochIsTheLowestFiniteObjectiveAndTheEarliestOfEqualOnes) {
  const double nan = std::nan("");
  auto records = [](std::vector<double> losses) {
    std::vector<EpochRecord> out;
    for (size_t i = 0; i < losses.size(); ++i) {
      EpochRecord r;
      r.epoch = static_cast<int>(i) + 1;
      r.val_loss = losses[i];
      out.push_back(r);
    }
    return out;
  };
  EXPECT_EQ(best_epoch(records({3, 1, 2, 1})), 2);
  EXPECT_EQ(best_epoch(records({nan, 5, nan, 4})), 4);
  EXPECT_EQ(best_epoch(records({nan, nan})), 0);
  EXPECT_EQ(best_epoch({}), 0);
  // An epoch record without val_loss (written before it existed) reads as NaN.
  Result<EpochRecord> old = epoch_record_from_json(
      {{"epoch", 1},
       {"loss", 2.0},
       {"seconds", 1.0},
       {"val", {{"obs_mse", 1.0}, {"action_mse", 1.0}, {"policy_mse", 1.0}}}});
  ASSERT_TRUE(old.ok());
  EXPECT_TRUE(std::isnan(old->val_loss));
}

TEST(Trainer, SameResultWithOneAndTwoThreads) {
  const Dataset d = periodic_dataset(6, 2, 2, 16, 2);
  TrainHooks one, two;
  one.threads = 1;
  two.threads = 2;
  Result<TrainOutcome> a = train(d, tiny_config(2), Flags{}, 7, one);
  Result<TrainOutcome> b = train(d, tiny_config(2), Flags{}, 7, two);
  ASSERT_TRUE(a.ok() && b.ok());
  expect_same_outcome(*a, *b);
  Result<TrainOutcome> c = train(d, tiny_config(2), Flags{}, 8, one);
  ASSERT_TRUE(c.ok());
  EXPECT_NE(a->test.obs_mse, c->test.obs_mse);
}

TEST(Trainer, ResumeAfterInterruptionGivesTheSameResult) {
  const Dataset d = periodic_dataset(6, 2, 2, 16, 3);
  Flags flags;
  flags.complex_rc = false;
  TrainHooks plain;
  Result<TrainOutcome> full = train(d, tiny_config(3), flags, 5, plain);
  ASSERT_TRUE(full.ok());

  // Interrupted after epoch 1: the cancel flag is raised once its state is on disk.
  std::atomic<bool> cancel{false};
  TrainHooks first;
  const testing::ScratchDir scratch("trainer-resume");
  first.state_dir = scratch.str();
  first.cancel = &cancel;
  first.on_epoch = [&](const EpochRecord& r) {
    EXPECT_TRUE(std::filesystem::exists(first.state_dir + "/" + kResumeStateFile));
    if (r.epoch == 1) cancel = true;
  };
  Result<TrainOutcome> cut = train(d, tiny_config(3), flags, 5, first);
  ASSERT_FALSE(cut.ok());
  EXPECT_EQ(cut.status().code(), Status::Code::kCancelled);
  EXPECT_NE(cut.status().message().find("epoch 2"), std::string::npos);

  TrainHooks again;
  again.state_dir = first.state_dir;
  again.resume = true;
  again.threads = 2;
  int first_epoch_run = 0;
  again.on_progress = [&](int epoch, long, long, double) {
    if (first_epoch_run == 0) first_epoch_run = epoch;
  };
  Result<TrainOutcome> resumed = train(d, tiny_config(3), flags, 5, again);
  ASSERT_TRUE(resumed.ok()) << resumed.status().message();
  EXPECT_EQ(first_epoch_run, 2);
  expect_same_outcome(*full, *resumed);

  // A state of another job is refused.
  Result<TrainOutcome> other = train(d, tiny_config(3), flags, 6, again);
  ASSERT_FALSE(other.ok());
  EXPECT_EQ(other.status().code(), Status::Code::kFailedPrecondition);
}

TEST(Trainer, CancelStopsBetweenSteps) {
  const Dataset d = periodic_dataset(4, 1, 1, 12, 4);
  std::atomic<bool> cancel{false};
  long steps = 0;
  TrainHooks hooks;
  hooks.cancel = &cancel;
  hooks.on_progress = [&](int, long step, long, double) {
    steps = step;
    if (step == 5) cancel = true;
  };
  Result<TrainOutcome> out = train(d, tiny_config(3), Flags{}, 1, hooks);
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.status().code(), Status::Code::kCancelled);
  EXPECT_EQ(steps, 5);
}

TEST(Trainer, NonFiniteLossNamesEpochAndStep) {
  const Dataset d = periodic_dataset(4, 1, 1, 12, 5);
  TrainConfig c = tiny_config(2);
  c.lr = 1e30;
  Result<TrainOutcome> out = train(d, c, Flags{}, 1, TrainHooks{});
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.status().code(), Status::Code::kFailedPrecondition);
  EXPECT_NE(out.status().message().find("non-finite at epoch 1, step "), std::string::npos)
      << out.status().message();
}

TEST(Trainer, WithoutDTheActionMseIsTheSameForEverySeed) {
  const Dataset d = periodic_dataset(4, 2, 2, 12, 6);
  Flags flags;
  flags.dynamics = false;
  Result<TrainOutcome> a = train(d, tiny_config(1), flags, 1, TrainHooks{});
  Result<TrainOutcome> b = train(d, tiny_config(1), flags, 2, TrainHooks{});
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->test.action_mse, b->test.action_mse);
  EXPECT_EQ(a->epochs[0].val.action_mse, b->epochs[0].val.action_mse);
  EXPECT_NE(a->test.policy_mse, b->test.policy_mse);
  EXPECT_NE(a->test.obs_mse, b->test.obs_mse);
}

TEST(Trainer, RefusesJobsThatDoNotFit) {
  Dataset d = periodic_dataset(2, 1, 1, 10, 7);
  TrainConfig c = tiny_config(1);
  c.lr = 0;
  EXPECT_EQ(train(d, c, Flags{}, 1, TrainHooks{}).status().code(), Status::Code::kInvalidArgument);
  Dataset no_train = d;
  for (Trajectory& t : no_train.trajectories) t.split = "test";
  EXPECT_EQ(train(no_train, tiny_config(1), Flags{}, 1, TrainHooks{}).status().code(),
            Status::Code::kInvalidArgument);
  Dataset bad_norm = d;
  bad_norm.normalization.obs_std.resize(1);
  EXPECT_EQ(train(bad_norm, tiny_config(1), Flags{}, 1, TrainHooks{}).status().code(),
            Status::Code::kInvalidArgument);
}

TEST(Trainer, RaggedTrajectoriesTrain) {
  Dataset d = periodic_dataset(5, 1, 2, 14, 8);
  for (int i : {0, 2, 6}) {
    Trajectory& t = d.trajectories[i];
    t.obs.conservativeResize(7 + i, Eigen::NoChange);
    t.act.conservativeResize(7 + i, Eigen::NoChange);
  }
  Result<TrainOutcome> out = train(d, tiny_config(1), Flags{}, 1, TrainHooks{});
  ASSERT_TRUE(out.ok()) << out.status().message();
  EXPECT_EQ(out->latents[0].states.rows(), 6);
  EXPECT_EQ(out->latents[1].states.rows(), 13);
  EXPECT_TRUE(std::isfinite(out->test.obs_mse));
}

#ifdef PHRI_COUNT_ALLOCATIONS
// The step loop's own buffers are sized at the first step; after it, the only heap blocks a
// step takes are those of oneDNN's primitive execution (testing::kStepAllocationBound), the same
// number at every step but for a thread's one-time blocks (testing::steady_allocations).
// (Before the products moved to oneDNN this was zero; the test now pins that nothing grows or
// is resized.)
TEST(Trainer, StepLoopAllocatesTheSameSmallCountAtEveryStepAfterItsFirst) {
  const Dataset d = periodic_dataset(8, 1, 1, 15, 9);
  for (int threads : {1, 2}) {
    SCOPED_TRACE(threads);
    const std::vector<long> per_step = testing::step_allocations(d, tiny_config(1), threads);
    ASSERT_EQ(per_step.size(), 2u * 14 - 1);  // across both batches of the epoch
    EXPECT_TRUE(testing::steady_allocations(per_step, threads));
    EXPECT_LE(per_step[0], testing::kStepAllocationBound);
  }
}
#endif

}  // namespace
}  // namespace phri
