// phri import: validates a dataset folder (docs/formats.md#dataset-folder) and prints what it
// holds.
#include <cstdio>
#include <iostream>
#include <map>
#include <string>

#include "cli/commands.h"
#include "cli/exit_code.h"
#include "phri/dataset.h"

namespace phri::cli {
namespace {

// "motion=rotation speed=slow arm=left" for the rope task's labels, else all labels k=v.
std::string condition_of(const Trajectory& t) {
  std::string out;
  auto add = [&](const std::string& k, const std::string& v) {
    out += (out.empty() ? "" : " ") + k + "=" + v;
  };
  for (const char* k : {"motion", "speed", "arm"}) {
    if (auto it = t.labels.find(k); it != t.labels.end()) add(k, it->second);
  }
  for (const auto& [k, v] : t.labels) {
    if (k != "motion" && k != "speed" && k != "arm") add(k, v);
  }
  return out.empty() ? "(no labels)" : out;
}

int run_import(const std::string& dir) {
  auto ds = read_dataset(dir);
  if (!ds.ok()) return exit_code_for(ds.status());
  const Dataset& d = *ds;
  long min_steps = -1, max_steps = 0, total = 0;
  std::map<std::string, std::map<std::string, int>> by_condition;  // condition → split → n
  std::map<std::string, int> by_split;
  for (const Trajectory& t : d.trajectories) {
    const long n = static_cast<long>(t.obs.rows());
    min_steps = min_steps < 0 ? n : std::min(min_steps, n);
    max_steps = std::max(max_steps, n);
    total += n;
    ++by_split[t.split];
    ++by_condition[condition_of(t)][t.split];
  }
  std::printf("%s: valid dataset \"%s\"\n", dir.c_str(), d.name.c_str());
  std::printf("  dt %.6g s, obs_dim %d, act_dim %d\n", d.dt, d.obs_dim, d.act_dim);
  std::printf("  %zu trajectories: %d train, %d val, %d test\n", d.trajectories.size(),
              by_split["train"], by_split["val"], by_split["test"]);
  std::printf("  steps per trajectory %ld..%ld, %ld in all\n", min_steps, max_steps, total);
  std::printf("\n  %-40s %6s %6s %6s\n", "condition", "train", "val", "test");
  for (auto& [cond, splits] : by_condition) {
    std::printf("  %-40s %6d %6d %6d\n", cond.c_str(), splits["train"], splits["val"],
                splits["test"]);
  }
  return 0;
}

}  // namespace

void register_import(CLI::App& app, int* exit_code) {
  auto dir = std::make_shared<std::string>();
  CLI::App* cmd =
      app.add_subcommand("import",
                         "Validate a dataset folder (manifest.json + one CSV per trajectory, "
                         "docs/formats.md#dataset-folder) and print a "
                         "summary; errors name the file, row and column and exit with code 2");
  cmd->add_option("dir", *dir, "Dataset folder")->required();
  cmd->callback([dir, exit_code] { *exit_code = run_import(*dir); });
}

}  // namespace phri::cli
