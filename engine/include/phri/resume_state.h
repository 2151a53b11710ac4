// The state a job needs to continue after an interruption (docs/formats.md#resume-state): every
// trainable tensor, the optimizer state, the RNG streams, the epochs done and their records. Stored
// as a safetensors file that is never served: tensors "param.<name>", "opt.<name>.m|v|v_max",
// "opt.<name>.big_w" (F64 [1]), "opt.<name>.k" (I64 [1]), and, once an epoch has a validation
// objective, "best.<name>": the tensors of the best epoch so far (best_epoch()); metadata "format"
// ("phri-resume/1"), "identity", "epoch", "epochs" and "rng" as JSON strings.
// Plain values; no shared state.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "phri/epoch_record.h"
#include "phri/parameter.h"
#include "phri/rng.h"
#include "phri/status.h"
#include "phri/td_amsgrad.h"

namespace phri {

struct NamedTensor {
  std::string name;
  std::vector<float> values;
};

struct ResumeState {
  // What the job is (config, flags, seed, dimensions): a state is only resumed by the same job.
  nlohmann::json identity;
  int epoch = 0;                    // epochs completed
  std::vector<EpochRecord> epochs;  // their records
  std::vector<NamedTensor> parameters;
  std::vector<NamedTensor> best_parameters;  // of best_epoch(epochs); empty when it is 0
  std::vector<TensorOptimizerState<float>> optimizer;
  Rng::State shuffle_rng{};
  Rng::State noise_rng{};
};

// The values of the given tensors, by name.
std::vector<NamedTensor> copy_parameters(const std::vector<ParameterRef<float>>& params);
// Copies stored values into the tensors. InvalidArgument (nothing changed) when the names,
// order or sizes differ.
Status restore_parameters(const std::vector<NamedTensor>& stored,
                          const std::vector<ParameterRef<float>>& params);

// Writes the state atomically (temporary name, fsync, rename).
Status write_resume_state(const std::string& path, const ResumeState& state);
// NotFound when there is no file; InvalidArgument when it is not a resume state.
Result<ResumeState> read_resume_state(const std::string& path);

}  // namespace phri
