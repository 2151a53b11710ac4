#include "jobs/checkpoint_check.h"

#include <filesystem>

#include "jobs/job_files.h"
#include "phri/file_io.h"

namespace phri::server {

std::optional<CheckpointProblem> checkpoint_problem(const std::string& data_dir,
                                                    const JobRecord& job) {
  const std::string id = std::to_string(job.id);
  const std::string name = "jobs/" + id + "/model.safetensors";
  const std::string path = checkpoint_path(data_dir, job.id);
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec) || !is_inside(data_dir, path)) {
    return CheckpointProblem{"missing_file",
                             "job " + id + "'s checkpoint " + name +
                                 " is missing from the data folder: the job's numbers are kept, "
                                 "but its model is gone; restore the file from a backup or train "
                                 "the job again in a new sweep"};
  }
  if (job.checkpoint_etag.empty()) return std::nullopt;
  Result<std::string> digest = file_digest(path);
  if (digest.ok() && *digest == job.checkpoint_etag) return std::nullopt;
  return CheckpointProblem{
      "corrupt_file",
      "job " + id + "'s checkpoint " + name +
          " no longer matches the digest recorded when the job finished (" + job.checkpoint_etag +
          ", the file now " + (digest.ok() ? *digest : digest.status().message()) +
          "): it was damaged or truncated on disk and is not used; restore it from a backup or "
          "train the job again in a new sweep"};
}

}  // namespace phri::server
