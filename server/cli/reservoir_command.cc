// phri reservoir: the free-response analysis of one reservoir (docs/model.md#reservoirs, paper Fig.
// sim_crc), or with --memory its fading-memory measures (docs/reservoir-memory.md), at the knobs
// --rc-radius, --rc-leak, --rc-phase. Writes DIR/traces.csv and DIR/spectrum.csv (with --memory
// DIR/memory.csv and DIR/echo.csv) when --out is given, and prints one JSON line.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <system_error>

#include "cli/commands.h"
#include "cli/exit_code.h"
#include "phri/file_io.h"
#include "phri/free_response.h"
#include "phri/reservoir_memory.h"
#include "phri/train_config.h"

namespace phri::cli {
namespace {

struct ReservoirArgs {
  bool complex = false;
  bool real = false;
  int n = 1000;
  int inputs = 3;
  uint64_t seed = 0;
  bool memory = false;
  bool inputs_given = false;
  ReservoirKnobs knobs;
  std::string out;
};

std::string number(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", x);
  return buf;
}

// traces.csv: step, then Re(h) of each sampled neuron (column n<index>).
std::string traces_csv(const FreeResponse& r) {
  std::string s = "step";
  for (int j : r.neurons) s += ",n" + std::to_string(j);
  s += "\n";
  for (Index t = 0; t < r.traces.rows(); ++t) {
    s += std::to_string(t);
    for (Index i = 0; i < r.traces.cols(); ++i) s += "," + number(r.traces(t, i));
    s += "\n";
  }
  return s;
}

// spectrum.csv: frequency (cycles/step), input-window and free-window magnitudes.
std::string spectrum_csv(const FreeResponse& r) {
  std::string s = "frequency,input,free\n";
  for (size_t k = 0; k < r.frequencies.size(); ++k) {
    s += number(r.frequencies[k]) + "," + number(r.spectrum_input[k]) + "," +
         number(r.spectrum_free[k]) + "\n";
  }
  return s;
}

// Creates the --out folder (and its parents) unless it exists as a folder.
Status make_folder(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec)) {
    return Status::InvalidArgument(dir + ": exists and is not a folder");
  }
  fs::create_directories(dir, ec);
  if (ec) return Status::IoError(dir + ": " + ec.message());
  return Status::Ok();
}

Status write_outputs(const std::string& dir, const FreeResponse& r) {
  namespace fs = std::filesystem;
  if (Status s = make_folder(dir); !s.ok()) return s;
  Status s = write_file_atomic((fs::path(dir) / "traces.csv").string(), traces_csv(r));
  if (!s.ok()) return s;
  return write_file_atomic((fs::path(dir) / "spectrum.csv").string(), spectrum_csv(r));
}

// The knobs checked as the config keys are; the field is the flag's name.
Status check_knobs(const ReservoirKnobs& k) {
  TrainConfig c;
  c.rc_radius = k.radius;
  c.rc_leak = k.leak;
  c.rc_phase = k.phase;
  return validate_config(c);
}

std::string flag_of(const std::string& field) {
  std::string flag = "--" + field;
  for (char& ch : flag) ch = ch == '_' ? '-' : ch;
  return flag;
}

nlohmann::ordered_json knobs_json(const ReservoirKnobs& k) {
  return {{"rc_radius", k.radius}, {"rc_leak", k.leak}, {"rc_phase", k.phase}};
}

// memory.csv: delay k, r²_k; echo.csv: step, distance of the two states.
Status write_memory_outputs(const std::string& dir, const ReservoirMemory& m) {
  namespace fs = std::filesystem;
  if (Status s = make_folder(dir); !s.ok()) return s;
  std::string memory = "delay,r2\n", echo = "step,distance\n";
  for (size_t k = 0; k < m.memory.r2.size(); ++k) {
    memory += std::to_string(k + 1) + "," + number(m.memory.r2[k]) + "\n";
  }
  for (size_t t = 0; t < m.echo.distance.size(); ++t) {
    echo += std::to_string(t) + "," + number(m.echo.distance[t]) + "\n";
  }
  Status s = write_file_atomic((fs::path(dir) / "memory.csv").string(), memory);
  if (!s.ok()) return s;
  return write_file_atomic((fs::path(dir) / "echo.csv").string(), echo);
}

int run_memory(const ReservoirArgs& a) {
  if (a.inputs_given) {
    return exit_code_for(Status::InvalidArgument(
        "--inputs: the memory measures drive a reservoir with one input (leave --inputs out)"));
  }
  ReservoirMemoryOptions o;
  o.n = a.n;
  o.complex = a.complex;
  o.seed = a.seed;
  o.knobs = a.knobs;
  Result<ReservoirMemory> m = reservoir_memory(o);
  if (!m.ok()) {
    return exit_code_for(
        Status::InvalidArgument(flag_of(m.status().field()) + ": " + m.status().message()));
  }
  if (!a.out.empty()) {
    if (Status s = write_memory_outputs(a.out, *m); !s.ok()) return exit_code_for(s);
  }
  const nlohmann::ordered_json steps =
      m->echo.steps ? nlohmann::ordered_json(*m->echo.steps) : nlohmann::ordered_json(nullptr);
  const nlohmann::ordered_json line = {
      {"kind", a.complex ? "crc" : "rc"},
      {"n", a.n},
      {"seed", a.seed},
      {"knobs", knobs_json(a.knobs)},
      {"memory_capacity", m->memory.capacity},
      {"r2", m->memory.r2},
      {"echo_steps", steps},
      {"echo_final_ratio", m->echo.distance.back() / m->echo.distance.front()},
      {"linear_radius", m->linear_radius}};
  std::cout << line.dump() << std::endl;
  return 0;
}

int run_reservoir(const ReservoirArgs& a) {
  if (a.complex == a.real) {
    return exit_code_for(
        Status::InvalidArgument("reservoir: give exactly one of --complex or --real"));
  }
  if (Status s = check_knobs(a.knobs); !s.ok()) {
    return exit_code_for(Status::InvalidArgument(flag_of(s.field()) + ": " + s.message()));
  }
  if (a.memory) return run_memory(a);
  FreeResponseOptions o;
  o.n = a.n;
  o.inputs = a.inputs;
  o.complex = a.complex;
  o.seed = a.seed;
  o.knobs = a.knobs;
  Result<FreeResponse> r = free_response(o);
  if (!r.ok()) {
    return exit_code_for(
        Status::InvalidArgument("--" + r.status().field() + ": " + r.status().message()));
  }
  if (!a.out.empty()) {
    if (Status s = write_outputs(a.out, *r); !s.ok()) return exit_code_for(s);
  }
  const nlohmann::ordered_json line = {{"kind", a.complex ? "crc" : "rc"},
                                       {"n", a.n},
                                       {"inputs", a.inputs},
                                       {"seed", a.seed},
                                       {"knobs", knobs_json(a.knobs)},
                                       {"rms_input", r->rms_input},
                                       {"rms_free", r->rms_free},
                                       {"ratio", r->ratio},
                                       {"dominant_frequencies", r->dominant_frequencies}};
  std::cout << line.dump() << std::endl;
  return 0;
}

}  // namespace

void register_reservoir(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<ReservoirArgs>();
  CLI::App* cmd = app.add_subcommand(
      "reservoir",
      "Free response of one reservoir (docs/model.md#reservoirs): random inputs for 100 steps, "
      "then none for 400; prints one JSON line, writes traces.csv and spectrum.csv with --out. "
      "With --memory: its memory capacity, echo-state test and linearized radius "
      "(docs/reservoir-memory.md), memory.csv and echo.csv with --out");
  cmd->add_flag("--complex", args->complex, "Complex reservoir (CRC)");
  cmd->add_flag("--real", args->real, "Real reservoir (RC)");
  cmd->add_option("--n", args->n, "Neurons, 1..2000")->capture_default_str();
  CLI::Option* inputs =
      cmd->add_option("--inputs", args->inputs, "Input dimension, 1..64")->capture_default_str();
  cmd->add_option("--seed", args->seed, "Reservoir seed")->capture_default_str();
  cmd->add_flag("--memory", args->memory,
                "Memory capacity, echo-state test and linearized radius (one input; n <= 1000)");
  cmd->add_option("--rc-radius", args->knobs.radius, "Spectral radius of w_rc, (0, 2)")
      ->capture_default_str();
  cmd->add_option("--rc-leak", args->knobs.leak, "Largest leak magnitude, (0, 1]")
      ->capture_default_str();
  cmd->add_option("--rc-phase", args->knobs.phase, "Fraction of CRC's leak phase bound, [0, 1]")
      ->capture_default_str();
  cmd->add_option("--out", args->out,
                  "Folder for traces.csv and spectrum.csv (with --memory memory.csv and "
                  "echo.csv), created");
  cmd->callback([args, inputs, exit_code] {
    args->inputs_given = inputs->count() > 0;
    *exit_code = run_reservoir(*args);
  });
}

}  // namespace phri::cli
