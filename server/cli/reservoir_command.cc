// phri reservoir: the free-response analysis of one reservoir (docs/model.md#reservoirs, paper Fig.
// sim_crc). Writes DIR/traces.csv and DIR/spectrum.csv when --out is given, and prints one JSON
// line.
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

namespace phri::cli {
namespace {

struct ReservoirArgs {
  bool complex = false;
  bool real = false;
  int n = 1000;
  int inputs = 3;
  uint64_t seed = 0;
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

Status write_outputs(const std::string& dir, const FreeResponse& r) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec)) {
    return Status::InvalidArgument(dir + ": exists and is not a folder");
  }
  fs::create_directories(dir, ec);
  if (ec) return Status::IoError(dir + ": " + ec.message());
  Status s = write_file_atomic((fs::path(dir) / "traces.csv").string(), traces_csv(r));
  if (!s.ok()) return s;
  return write_file_atomic((fs::path(dir) / "spectrum.csv").string(), spectrum_csv(r));
}

int run_reservoir(const ReservoirArgs& a) {
  if (a.complex == a.real) {
    return exit_code_for(
        Status::InvalidArgument("reservoir: give exactly one of --complex or --real"));
  }
  FreeResponseOptions o;
  o.n = a.n;
  o.inputs = a.inputs;
  o.complex = a.complex;
  o.seed = a.seed;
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
      "then none for "
      "400; prints one JSON line, writes traces.csv and spectrum.csv with --out");
  cmd->add_flag("--complex", args->complex, "Complex reservoir (CRC)");
  cmd->add_flag("--real", args->real, "Real reservoir (RC)");
  cmd->add_option("--n", args->n, "Neurons, 1..2000")->capture_default_str();
  cmd->add_option("--inputs", args->inputs, "Input dimension, 1..64")->capture_default_str();
  cmd->add_option("--seed", args->seed, "Reservoir seed")->capture_default_str();
  cmd->add_option("--out", args->out, "Folder for traces.csv and spectrum.csv (created)");
  cmd->callback([args, exit_code] { *exit_code = run_reservoir(*args); });
}

}  // namespace phri::cli
