// What a PhriModel is built from, in the model's own types: its shape (dimensions from the data,
// sizes and reservoir knobs) and the ±D±A±C flags (docs/model.md#modules) written like "+D+A+C".
// The training config (phri/train_config.h) maps its keys onto these; the model knows nothing
// of training.
#pragma once

#include <string>
#include <vector>

#include "phri/reservoir.h"
#include "phri/status.h"

namespace phri {

struct ModelShape {
  int obs_dim = 60;
  int act_dim = 3;
  int state_dim = 3;
  int n_rc = 1000;
  int hidden = 100;
  int history_dim = 16;
  ReservoirKnobs knobs;  // of both reservoirs
};

struct Flags {
  bool dynamics = true;    // D: ã_t feeds dyn (else the ones vector)
  bool auxiliary = true;   // A: the β3 policy likelihood term
  bool complex_rc = true;  // C: complex reservoirs (else real)
};

// Parses "+D+A+C", "-D-A-C", ... (exactly the three letters in order D, A, C; the typographic
// minus U+2212 reads as '-'). Anything else is an InvalidArgument naming the field "flags".
Result<Flags> parse_flags(const std::string& text);
std::string to_string(const Flags& flags);
// The eight conditions in the paper's table order, -D-A-C first, +D+A+C last.
std::vector<std::string> all_conditions();

}  // namespace phri
