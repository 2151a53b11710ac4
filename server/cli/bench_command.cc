// phri bench: training throughput of the real step loop on random data of a preset's shapes,
// printed as one JSON line (see phri/bench.h).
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
};

int run_bench_command(const BenchArgs& a) {
  Result<Flags> flags = parse_flags(a.flags);
  if (!flags.ok()) return exit_code_for(flags.status());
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
  cmd->add_option("--seconds", args->seconds, "Timed seconds after warm-up")->capture_default_str();
  cmd->add_option("--steps", args->steps, "Time steps per random trajectory")
      ->capture_default_str();
  cmd->add_option("--seed", args->seed, "Seed of the model and the random data")
      ->capture_default_str();
  cmd->add_option("--flags", args->flags, "Ablation condition, e.g. +D+A+C")->capture_default_str();
  cmd->callback([args, exit_code] { *exit_code = run_bench_command(*args); });
}

}  // namespace phri::cli
