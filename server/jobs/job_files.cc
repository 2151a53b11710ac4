#include "jobs/job_files.h"

#include <filesystem>

#include "phri/trainer.h"

namespace phri::server {

namespace fs = std::filesystem;

std::string job_folder(const std::string& data_dir, int64_t job_id) {
  return (fs::path(data_dir) / "jobs" / std::to_string(job_id)).string();
}

std::string checkpoint_path(const std::string& data_dir, int64_t job_id) {
  return (fs::path(job_folder(data_dir, job_id)) / "model.safetensors").string();
}

std::string best_checkpoint_path(const std::string& data_dir, int64_t job_id) {
  return (fs::path(job_folder(data_dir, job_id)) / "best.safetensors").string();
}

std::string resume_state_dir(const std::string& data_dir, int64_t job_id) {
  return (fs::path(job_folder(data_dir, job_id)) / "state").string();
}

std::string resume_state_path(const std::string& data_dir, int64_t job_id) {
  return (fs::path(resume_state_dir(data_dir, job_id)) / kResumeStateFile).string();
}

}  // namespace phri::server
