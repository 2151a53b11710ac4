// state_dim as a config key: a job with a 6-D state trains, evaluates, writes a checkpoint whose
// tensors have the 6-D shapes, gives 6-D latents, and resumes; states saved before state_dim was
// a key still belong to their job.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "engine/periodic_dataset.h"
#include "phri/checkpoint.h"
#include "phri/resume_state.h"
#include "phri/train_config.h"
#include "phri/trainer.h"
#include "scratch_dir.h"

namespace phri {
namespace {

using phri::testing::periodic_dataset;

TrainConfig six_d_config(int epochs) {
  Result<TrainConfig> c = preset_config("smoke");
  EXPECT_TRUE(c.ok());
  const std::vector<std::string> overrides = {"state_dim=6",
                                              "n_rc=30",
                                              "hidden=8",
                                              "history_dim=4",
                                              "batch=4",
                                              "lr=0.003",
                                              "epochs=" + std::to_string(epochs)};
  for (const std::string& a : overrides) {
    Status s = apply_override(*c, a);
    EXPECT_TRUE(s.ok()) << a << ": " << s.message();
  }
  return *c;
}

std::vector<int64_t> shape_of(const SafetensorsFile& file, const std::string& name) {
  const SafeTensor* t = file.find(name);
  EXPECT_NE(t, nullptr) << name;
  return t == nullptr ? std::vector<int64_t>{} : t->shape;
}

TEST(StateDim, SixDimensionalJobTrainsEvaluatesAndWritesSixDimensionalShapes) {
  const Dataset d = periodic_dataset(8, 2, 2, 20, 1);  // obs_dim 4, act_dim 2
  const TrainConfig config = six_d_config(1);
  ASSERT_EQ(config.state_dim, 6);
  const testing::ScratchDir scratch("state-dim");
  TrainHooks hooks;
  hooks.checkpoint_path = scratch.file("checkpoint.safetensors");
  Result<TrainOutcome> out = train(d, config, Flags{}, 2, hooks);
  ASSERT_TRUE(out.ok()) << out.status().message();

  // It evaluates: finite metrics on every split it reports.
  ASSERT_EQ(out->epochs.size(), 1u);
  EXPECT_TRUE(std::isfinite(out->epochs[0].loss));
  EXPECT_GT(out->epochs[0].val.obs_mse, 0);
  for (double m : {out->test.obs_mse, out->test.action_mse, out->test.policy_mse}) {
    EXPECT_TRUE(std::isfinite(m) && m > 0) << m;
  }
  ASSERT_EQ(out->latents.size(), d.trajectories.size());
  for (const LatentTrajectory& l : out->latents) {
    EXPECT_EQ(l.states.cols(), 6);
    EXPECT_EQ(l.states.rows(), 19);
    EXPECT_TRUE(l.states.allFinite());
  }
  const std::string csv = latent_csv(*out);
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "trajectory,split,arm,motion,speed,step,s0,s1,s2,s3,s4,s5");

  Result<SafetensorsFile> ckpt = read_safetensors(hooks.checkpoint_path);
  ASSERT_TRUE(ckpt.ok()) << ckpt.status().message();
  const int64_t h = 8, s = 6, o = 4, a = 2, f = 4;
  // PyTorch's [out, in] weights: the state is q's and p's output (μ and σ), dyn's input with
  // the action, dyn's output, the decoder's and the policy's input.
  EXPECT_EQ(shape_of(*ckpt, "enc_s.6.weight"), (std::vector<int64_t>{2 * s, h}));
  EXPECT_EQ(shape_of(*ckpt, "enc_s.0.weight"), (std::vector<int64_t>{h, o + f}));
  EXPECT_EQ(shape_of(*ckpt, "prior_s.6.weight"), (std::vector<int64_t>{2 * s, h}));
  EXPECT_EQ(shape_of(*ckpt, "dyn.0.weight"), (std::vector<int64_t>{h, s + a}));
  EXPECT_EQ(shape_of(*ckpt, "dyn.6.weight"), (std::vector<int64_t>{s, h}));
  EXPECT_EQ(shape_of(*ckpt, "dec.0.weight"), (std::vector<int64_t>{h, s}));
  EXPECT_EQ(shape_of(*ckpt, "policy.0.weight"), (std::vector<int64_t>{h, s + f}));
  // The state reservoir takes s_t: its n_in × N input weights' rows (the sources) are 0 … 5.
  const SafeTensor* w_in = ckpt->find("rc_s.w_in.index");
  ASSERT_NE(w_in, nullptr);
  ASSERT_EQ(w_in->shape.size(), 2u);
  const std::vector<int64_t> index = w_in->values<int64_t>();
  int64_t widest = 0;
  for (size_t i = 0; i < index.size(); i += 2) widest = std::max(widest, index[i]);
  EXPECT_EQ(widest, s - 1);
  const nlohmann::json meta = nlohmann::json::parse(ckpt->metadata.at("config"));
  EXPECT_EQ(meta["state_dim"], 6);
}

TEST(StateDim, ResumesAndIsPartOfTheJobsIdentity) {
  const Dataset d = periodic_dataset(6, 2, 2, 16, 3);
  Result<TrainOutcome> full = train(d, six_d_config(2), Flags{}, 5, TrainHooks{});
  ASSERT_TRUE(full.ok()) << full.status().message();

  std::atomic<bool> cancel{false};
  const testing::ScratchDir scratch("state-dim-resume");
  TrainHooks first;
  first.state_dir = scratch.str();
  first.cancel = &cancel;
  first.on_epoch = [&](const EpochRecord& r) {
    if (r.epoch == 1) cancel = true;
  };
  ASSERT_FALSE(train(d, six_d_config(2), Flags{}, 5, first).ok());

  // The saved identity keeps the form it had before state_dim was a config key (the dimension
  // once, at its top level), so that the states of earlier jobs still match their job.
  Result<ResumeState> saved = read_resume_state(scratch.file(kResumeStateFile));
  ASSERT_TRUE(saved.ok()) << saved.status().message();
  EXPECT_EQ(saved->identity["state_dim"], 6);
  EXPECT_FALSE(saved->identity["config"].contains("state_dim"));

  TrainHooks again;
  again.state_dir = scratch.str();
  again.resume = true;
  Result<TrainOutcome> resumed = train(d, six_d_config(2), Flags{}, 5, again);
  ASSERT_TRUE(resumed.ok()) << resumed.status().message();
  EXPECT_EQ(resumed->test.obs_mse, full->test.obs_mse);
  ASSERT_EQ(resumed->latents.size(), full->latents.size());
  EXPECT_EQ(resumed->latents[0].states, full->latents[0].states);

  // The same job with another state dimension is another job.
  TrainConfig other = six_d_config(2);
  other.state_dim = 5;
  Result<TrainOutcome> refused = train(d, other, Flags{}, 5, again);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), Status::Code::kFailedPrecondition);
}

TEST(StateDim, OutOfRangeIsRefusedBeforeTraining) {
  const Dataset d = periodic_dataset(2, 1, 1, 8, 4);
  TrainConfig c = six_d_config(1);
  c.state_dim = 33;
  Result<TrainOutcome> out = train(d, c, Flags{}, 1, TrainHooks{});
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.status().code(), Status::Code::kInvalidArgument);
  EXPECT_EQ(out.status().field(), "state_dim");
}

}  // namespace
}  // namespace phri
