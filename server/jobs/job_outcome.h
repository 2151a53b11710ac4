// What every executor does alike around training a job: its config from the sweep's, the
// work one epoch is, and keeping the result of a job that succeeded. Stateless.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "phri/dataset.h"
#include "phri/status.h"
#include "phri/train_config.h"
#include "phri/trainer.h"
#include "store/store.h"

namespace phri::server {

// The paper preset with the sweep's config applied.
Result<TrainConfig> job_config(const nlohmann::json& sweep_config);

// Σ (T − 1) over the training trajectories: the sample-steps of one epoch.
double epoch_sample_steps(const JobData& data);

// The epochs a job has trained after step `step` (0-based) of `steps_per_epoch` in epoch
// `epoch` (1-based): epoch − 1 plus the fraction of this one.
double epochs_trained(int epoch, long step, long steps_per_epoch);
// A job's progress with `epochs_done` of its `epochs` trained: in [0, 0.999], since 1 is kept
// for a job that has succeeded.
double job_progress(double epochs_done, int epochs);

// Moves the checkpoints written at "<checkpoint_path>.partial" and
// "<best_checkpoint_path>.partial" into place (each when there is one) and returns the last
// checkpoint's digest, the ETag.
Result<std::string> keep_checkpoint(const std::string& data_dir, int64_t job_id);

// keep_checkpoint, then the job stored as succeeded with the ETag and its latents'
// separability. An error from the files leaves the job as it was (the caller decides); an
// error from the store names the database.
Status keep_succeeded(Store& store, const std::string& data_dir, int64_t job_id,
                      const TrainOutcome& outcome, double now);

// FailedPrecondition (field "id") saying how a final job ended: "job 3 has already succeeded".
Status already_ended(const JobRecord& job);

// Puts a failed or cancelled job back in the queue from scratch: its folder and its results go.
// FailedPrecondition in any other state; NotFound for an unknown id.
Status reset_for_retry(Store& store, const std::string& data_dir, int64_t job_id);

}  // namespace phri::server
