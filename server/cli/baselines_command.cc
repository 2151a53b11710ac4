// phri baselines: what a trivial answer scores on a dataset folder (see phri/baselines.h),
// printed as one JSON line.
#include <cstdio>
#include <string>

#include "cli/commands.h"
#include "cli/exit_code.h"
#include "phri/baselines.h"

namespace phri::cli {
namespace {

struct BaselinesArgs {
  std::string data;
  int state_dim = 3;
};

int run_baselines(const BaselinesArgs& a) {
  BaselineOptions options;
  options.state_dim = a.state_dim;
  Result<Baselines> result = compute_baselines_folder(a.data, options);
  if (!result.ok()) return exit_code_for(result.status());
  std::printf("%s\n", to_json(*result).dump().c_str());
  return 0;
}

}  // namespace

void register_baselines(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<BaselinesArgs>();
  CLI::App* cmd = app.add_subcommand(
      "baselines",
      "Score the trivial predictors (persistence, linear, rank-k, zero/ones actions, open loop) "
      "on a dataset folder's val and test splits, in normalized units (one JSON line)");
  cmd->add_option("--data", args->data, "Dataset folder (manifest.json + CSVs)")->required();
  cmd->add_option("--state-dim", args->state_dim,
                  "k of the rank-k baseline: the model's state_dim, 1..32")
      ->check(CLI::Range(1, 32))
      ->capture_default_str();
  cmd->callback([args, exit_code] { *exit_code = run_baselines(*args); });
}

}  // namespace phri::cli
