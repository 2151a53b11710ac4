// Training configuration (docs/model.md#training): presets, overrides from "key=value" strings or
// JSON, the config key table, and the model's shape taken from a config. The ablation flags
// (Flags, parse_flags) are the model's own (phri/model_options.h).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "phri/model_options.h"
#include "phri/status.h"

namespace phri {

struct TrainConfig {
  int epochs = 100;
  int batch = 44;
  double lr = 1e-4;
  int n_rc = 1000;
  int hidden = 100;
  int history_dim = 16;
  double beta1 = 0.1;                    // the paper's β1 (state KL)
  double beta2 = 0.1;                    // β2 (policy KL)
  double beta3 = 1.0;                    // β3 (auxiliary policy likelihood)
  std::string optimizer = "td-amsgrad";  // "td-amsgrad" | "adam"
  double opt_beta1 = 0.9;
  double opt_beta2 = 0.999;
  double opt_eps = 1e-8;
  double opt_k_dof = 1.0;
  double opt_decay = 0.999;  // λ of the decaying AmsGrad maximum
  // Reservoir knobs (docs/model.md#reservoirs): spectral radius of w_rc, the largest leak
  // magnitude |γ| ~ U(0, rc_leak], and the fraction of CRC's phase bound φ ~ U[0,
  // rc_phase·arccos(|γ|/2)). The defaults are the paper's.
  double rc_radius = 0.9;
  double rc_leak = 1.0;
  double rc_phase = 1.0;
  int state_dim = 3;  // dim s, the paper's 3; 1..32
  // The validation's open-loop errors every this many epochs and at the last one; its one-step
  // metrics every epoch (docs/metrics.md#validation-cadence). 1: every epoch.
  int val_open_loop_every = 5;
};

// "paper", "quick" or "smoke"; any other name is an InvalidArgument naming the field "preset".
Result<TrainConfig> preset_config(const std::string& name);
// The seed count a preset's sweep uses by default (paper 20, quick 2, smoke 1).
int preset_num_seeds(const std::string& name);

// Applies "key=value" (phri train --set). Unknown keys and bad values are InvalidArgument with
// the key as field.
Status apply_override(TrainConfig& config, const std::string& assignment);
// Applies a JSON object of config keys (the API's "config"); fields are named "config.<key>".
Status apply_json(TrainConfig& config, const nlohmann::json& overrides);
// Checks every key's range as apply_override does (for configs built in code).
// InvalidArgument naming the first bad key.
Status validate_config(const TrainConfig& config);
// The config keys' names, comma-separated, in the key table's order (for help texts).
std::string config_key_names();

// One row of the config key table (docs/model.md#config-keys-and-presets), the one list that
// apply_override, apply_json and validate_config check against.
struct ConfigKeyInfo {
  std::string name;
  std::string meaning;           // one line
  std::string kind;              // "integer", "real" or "enum"
  nlohmann::json default_value;  // the paper preset's
  std::string range;             // the allowed values as the table writes them: "integer 1 … 32",
                                 // "finite, > 0", "[0, 1)", "td-amsgrad or adam"
  // The numeric bounds (integer and real keys; null where there is none) and whether each is
  // excluded; the values of an enum key.
  nlohmann::json minimum, maximum;
  bool exclusive_minimum = false;
  bool exclusive_maximum = false;
  std::vector<std::string> values;
};
// Every config key, in the key table's order.
std::vector<ConfigKeyInfo> config_keys();
// {"name", "meaning", "kind", "default", "range", "minimum"?, "maximum"?,
// "exclusive_minimum"?, "exclusive_maximum"?, "values"?} (bounds only where there are some).
nlohmann::json to_json(const ConfigKeyInfo& key);
// All config keys of docs/model.md#training with their values.
nlohmann::json to_json(const TrainConfig& config);

// The shape of a job's model: dimensions from the data, sizes and reservoir knobs from the
// config.
ModelShape model_shape(const TrainConfig& config, int obs_dim, int act_dim);

}  // namespace phri
