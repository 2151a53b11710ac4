#include "jobs/job_outcome.h"

#include <algorithm>
#include <filesystem>

#include "analysis/latent_separability.h"
#include "jobs/job_files.h"
#include "phri/file_io.h"

namespace phri::server {

Result<TrainConfig> job_config(const nlohmann::json& sweep_config) {
  Result<TrainConfig> config = preset_config("paper");
  if (!config.ok()) return config;
  Status s = apply_json(*config, sweep_config);
  if (!s.ok()) return s;
  return config;
}

double epoch_sample_steps(const JobData& data) {
  double n = 0;
  for (const TrajectoryInfo& t : data.trajectories()) {
    if (t.split == "train" && t.steps > 1) n += static_cast<double>(t.steps - 1);
  }
  return n;
}

double epochs_trained(int epoch, long step, long steps_per_epoch) {
  const double within = steps_per_epoch > 0
                            ? static_cast<double>(step + 1) / static_cast<double>(steps_per_epoch)
                            : 0.0;
  return epoch - 1 + std::min(1.0, within);
}

double job_progress(double epochs_done, int epochs) {
  return std::min(0.999, std::max(0.0, epochs_done / epochs));
}

Result<std::string> keep_checkpoint(const std::string& data_dir, int64_t job_id) {
  const std::string path = checkpoint_path(data_dir, job_id);
  for (const std::string& kept : {best_checkpoint_path(data_dir, job_id), path}) {
    std::error_code ec;
    if (!std::filesystem::exists(kept + ".partial", ec)) continue;
    Status s = rename_durable(kept + ".partial", kept);
    if (!s.ok()) return s;
  }
  return file_digest(path);
}

Status keep_succeeded(Store& store, const std::string& data_dir, int64_t job_id,
                      const TrainOutcome& outcome, double now) {
  Result<std::string> etag = keep_checkpoint(data_dir, job_id);
  if (!etag.ok()) return etag.status();
  return store.finish_succeeded(job_id, outcome, score_latents(outcome.latents), *etag, now);
}

Status already_ended(const JobRecord& job) {
  return Status::FailedPrecondition("job " + std::to_string(job.id) + " has already " +
                                    (job.state == JobState::kSucceeded ? "succeeded"
                                     : job.state == JobState::kFailed  ? "failed"
                                                                       : "been cancelled"))
      .with_field("id");
}

Status reset_for_retry(Store& store, const std::string& data_dir, int64_t job_id) {
  Result<JobRecord> job = store.job(job_id);
  if (!job.ok()) return job.status();
  if (job->state != JobState::kFailed && job->state != JobState::kCancelled) {
    return Status::FailedPrecondition("job " + std::to_string(job_id) + " is " +
                                      to_string(job->state) +
                                      "; only failed or cancelled jobs can be retried")
        .with_field("id");
  }
  Status s = remove_all(job_folder(data_dir, job_id));
  if (!s.ok()) return s;
  Result<bool> reset = store.reset_for_retry(job_id);
  return reset.ok() ? Status::Ok() : reset.status();
}

}  // namespace phri::server
