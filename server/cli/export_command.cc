// phri export: reads a dataset folder and writes it back in the canonical form
// (docs/formats.md#dataset-folder).
#include <cstdio>
#include <filesystem>
#include <string>

#include "cli/commands.h"
#include "cli/exit_code.h"
#include "phri/dataset.h"

namespace phri::cli {
namespace {

struct ExportArgs {
  std::string data, out;
  bool force = false;
};

int run_export(const ExportArgs& a) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(a.out, ec)) {
    if (fs::equivalent(a.data, a.out, ec)) {
      return exit_code_for(Status::InvalidArgument("--out must differ from --data"));
    }
    if (!fs::is_directory(a.out, ec)) {
      return exit_code_for(Status::InvalidArgument(a.out + ": exists and is not a folder"));
    }
    if (!a.force && !fs::is_empty(a.out, ec)) {
      return exit_code_for(
          Status::InvalidArgument(a.out + ": folder is not empty (use --force to write into it)"));
    }
  }
  auto ds = read_dataset(a.data);
  if (!ds.ok()) return exit_code_for(ds.status());
  if (Status s = write_dataset(*ds, a.out); !s.ok()) return exit_code_for(s);
  std::printf("wrote %s: %zu trajectories, normalization included\n", a.out.c_str(),
              ds->trajectories.size());
  return 0;
}

}  // namespace

void register_export(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<ExportArgs>();
  CLI::App* cmd = app.add_subcommand(
      "export",
      "Read a dataset folder and write it in canonical form: manifest.json with normalization "
      "(computed from the training split when the source has none), CSVs with header "
      "o0..,a0.. and shortest round-trip numbers");
  cmd->add_option("--data", args->data, "Source dataset folder")->required();
  cmd->add_option("--out", args->out, "Output folder (created; must be empty unless --force)")
      ->required();
  cmd->add_flag("--force", args->force, "Write into a non-empty output folder");
  cmd->callback([args, exit_code] { *exit_code = run_export(*args); });
}

}  // namespace phri::cli
