// phri bench: training throughput of the real step loop on random data of a preset's shapes,
// or, with --data, a real job's epochs split into training steps and the rest; printed as one
// JSON line (see phri/bench.h).
#include <cstdio>
#include <string>

#include "cli/commands.h"
#include "cli/exit_code.h"
#include "phri/bench.h"

namespace phri::cli {
namespace {

struct BenchArgs {
  std::string preset = "paper";
  int threads = 1;
  double seconds = 5;
  int steps = 400;
  uint64_t seed = 1;
  std::string flags = "+D+A+C";
  std::string data;  // a dataset folder: time a real job's epochs instead
  int epochs = 3;
};

// The dataset staged in the folder for temporary files, then its epochs timed.
int run_epoch_bench_command(const BenchArgs& a, const Flags& flags) {
  Result<std::string> scratch = temp_folder();
  if (!scratch.ok()) return exit_code_for(scratch.status());
  Result<JobData> data = stage_dataset_folder(a.data, *scratch);
  if (!data.ok()) return exit_code_for(data.status());
  EpochBenchOptions options;
  options.preset = a.preset;
  options.threads = a.threads;
  options.epochs = a.epochs;
  options.seed = a.seed;
  options.flags = flags;
  Result<EpochBenchResult> result = run_epoch_bench(*data, options);
  if (!result.ok()) return exit_code_for(result.status());
  std::printf("%s\n", to_json(*result).dump().c_str());
  return 0;
}

int run_bench_command(const BenchArgs& a) {
  Result<Flags> flags = parse_flags(a.flags);
  if (!flags.ok()) return exit_code_for(flags.status());
  if (!a.data.empty()) return run_epoch_bench_command(a, *flags);
  BenchOptions options;
  options.preset = a.preset;
  options.threads = a.threads;
  options.seconds = a.seconds;
  options.steps = a.steps;
  options.seed = a.seed;
  options.flags = *flags;
  Result<BenchResult> result = run_bench(options);
  if (!result.ok()) return exit_code_for(result.status());
  std::printf("%s\n", to_json(*result).dump().c_str());
  return 0;
}

}  // namespace

void register_bench(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* cmd = app.add_subcommand(
      "bench",
      "Measure training throughput and its ratio to the machine's GEMM rate (one JSON line)");
  cmd->add_option("--preset", args->preset, "paper | quick")->capture_default_str();
  cmd->add_option("--threads", args->threads, "Worker threads")->capture_default_str();
  CLI::Option* seconds = cmd->add_option("--seconds", args->seconds, "Timed seconds after warm-up")
                             ->capture_default_str();
  CLI::Option* steps = cmd->add_option("--steps", args->steps, "Time steps per random trajectory")
                           ->capture_default_str();
  cmd->add_option("--seed", args->seed, "Seed of the model and the random data")
      ->capture_default_str();
  cmd->add_option("--flags", args->flags, "Ablation condition, e.g. +D+A+C")->capture_default_str();
  CLI::Option* data =
      cmd->add_option("--data", args->data,
                      "Dataset folder: train a real job on it and split each epoch's wall time "
                      "into its training steps and the rest (validation, open-loop metrics, "
                      "resume state)")
          ->excludes(seconds)
          ->excludes(steps);
  cmd->add_option("--epochs", args->epochs, "Epochs to time with --data (2 … 1000)")
      ->capture_default_str()
      ->needs(data);
  cmd->callback([args, exit_code] { *exit_code = run_bench_command(*args); });
}

}  // namespace phri::cli
