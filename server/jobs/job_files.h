// Where a job's files live in the data folder: <data>/jobs/<id>/ holds the checkpoint
// (model.safetensors, written as model.safetensors.partial first), the best epoch's checkpoint
// (best.safetensors, likewise) and the resume state (state/resume-state.safetensors). Pure
// functions.
#pragma once

#include <cstdint>
#include <string>

namespace phri::server {

std::string job_folder(const std::string& data_dir, int64_t job_id);
std::string checkpoint_path(const std::string& data_dir, int64_t job_id);
std::string best_checkpoint_path(const std::string& data_dir, int64_t job_id);
// The folder given to TrainHooks::state_dir, and the resume state file inside it.
std::string resume_state_dir(const std::string& data_dir, int64_t job_id);
std::string resume_state_path(const std::string& data_dir, int64_t job_id);

}  // namespace phri::server
