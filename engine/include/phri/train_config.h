// Training configuration (docs/model.md#training): presets, overrides from "key=value" strings or
// JSON, and the ablation flags (docs/model.md#modules) written like "+D+A+C".
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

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
// All config keys of docs/model.md#training with their values.
nlohmann::json to_json(const TrainConfig& config);

struct Flags {
  bool dynamics = true;    // D: ã_t feeds dyn (else the ones vector)
  bool auxiliary = true;   // A: the β3 policy likelihood term
  bool complex_rc = true;  // C: complex reservoirs (else real)
};

// Parses "+D+A+C", "-D-A-C", ... (exactly the three letters in order D, A, C).
Result<Flags> parse_flags(const std::string& text);
std::string to_string(const Flags& flags);
// The eight conditions in the paper's table order, -D-A-C first, +D+A+C last.
std::vector<std::string> all_conditions();

}  // namespace phri
