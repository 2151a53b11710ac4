// Trains one job (dataset, config, flags, seed) as docs/model.md#training: epochs of seeded
// shuffling, batches walked through time with one optimizer step per time step, validation after
// every epoch, test metrics and latent trajectories after the last. Fully determined by its inputs,
// whatever the thread count, and resumable from the state saved at every epoch.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "phri/dataset.h"
#include "phri/epoch_record.h"
#include "phri/job_data.h"
#include "phri/status.h"
#include "phri/tensor.h"
#include "phri/train_config.h"

namespace phri {

// μ_q (the state s_t) along one trajectory, steps t = 0 … T-2, evaluated with the final model.
struct LatentTrajectory {
  int trajectory = 0;  // index in the dataset
  std::string split;
  std::map<std::string, std::string> labels;
  MatrixF states;  // [T-1, state_dim]
};

struct TrainOutcome {
  std::vector<EpochRecord> epochs;  // all epochs, including those restored on resume
  SplitMetrics test;                // of the last epoch's model
  // The epoch with the lowest validation objective (best_epoch(); the last epoch when no
  // epoch has one) and the test metrics of its model (the same as test when it is the last).
  int best_epoch = 0;
  SplitMetrics best_test;
  std::vector<LatentTrajectory> latents;  // every trajectory of the dataset
};

struct TrainHooks {
  // Called between optimizer steps: epoch (1-based), step within the epoch, steps per epoch,
  // and the current step's loss.
  std::function<void(int epoch, long step, long steps_per_epoch, double loss)> on_progress;
  // Called after each epoch's validation, once the resume state of that epoch is on disk.
  std::function<void(const EpochRecord&)> on_epoch;
  // Checked between steps; when set, train returns Status::Cancelled.
  const std::atomic<bool>* cancel = nullptr;
  // Folder for the resume state (written atomically after every epoch); empty: none.
  std::string state_dir;
  // Continue from the resume state in state_dir when there is one.
  bool resume = false;
  // Where to write the safetensors checkpoint (docs/formats.md#model-checkpoint) after the last
  // epoch; empty: none.
  std::string checkpoint_path;
  // Where to write the best epoch's checkpoint (TrainOutcome::best_epoch; the same format);
  // empty: none.
  std::string best_checkpoint_path;
  // Worker threads this job may use (TBB arena); results do not depend on it.
  int threads = 1;
};

// The file name of the resume state inside TrainHooks::state_dir.
inline constexpr const char* kResumeStateFile = "resume-state.safetensors";

// Runs the whole job on its staged data. Errors: InvalidArgument for a config that does not fit
// the data, Cancelled, FailedPrecondition naming epoch and step when the loss becomes
// non-finite, IoError for the data, state or checkpoint files.
Result<TrainOutcome> train(const JobData& data, const TrainConfig& config, const Flags& flags,
                           uint64_t seed, const TrainHooks& hooks);
// The same for a dataset in memory, staged first in the folder for temporary files. The same
// numbers as train(stage_dataset(dataset, ...)).
Result<TrainOutcome> train(const Dataset& dataset, const TrainConfig& config, const Flags& flags,
                           uint64_t seed, const TrainHooks& hooks);

// {"config": config, "epochs": [...], "test": {...}, "best_epoch": n, "best_test": {...}}.
nlohmann::json metrics_json(const nlohmann::json& config, const TrainOutcome& outcome);
// The CSV of the latent trajectories: header trajectory,split,<label keys…>,step,s0,s1,…
// (label keys: the union over trajectories, sorted; a missing label is empty).
std::string latent_csv(const TrainOutcome& outcome);

}  // namespace phri
