// Whether a succeeded job's checkpoint (<data>/jobs/<id>/model.safetensors) is still the file the
// job wrote: present, and with the digest recorded when it finished (its ETag). Routes that serve
// or load the model ask this first, so that a file lost or damaged on disk is answered with the
// reason instead of being served or failing deep inside a model load. Stateless; reads the file.
#pragma once

#include <optional>
#include <string>

#include "store/records.h"

namespace phri::server {

struct CheckpointProblem {
  std::string code;     // "missing_file" or "corrupt_file"
  std::string message;  // what is wrong and what to do, naming the file relative to the folder
};

// Nothing when the job's checkpoint reads back with its recorded digest (or when no digest was
// recorded, and the file exists); else what is wrong. Only meaningful for a succeeded job.
std::optional<CheckpointProblem> checkpoint_problem(const std::string& data_dir,
                                                    const JobRecord& job);

}  // namespace phri::server
