// phri: one binary, subcommands over the engine, store and API.
#include <CLI/CLI.hpp>
#include <iostream>

#include "cli/commands.h"

int main(int argc, char** argv) {
  CLI::App app{"phri — latent models of periodic physical human-robot interaction"};
  app.set_version_flag("--version", PHRI_VERSION);
  app.require_subcommand(1);
  int exit_code = 0;
  phri::cli::register_simulate(app, &exit_code);
  phri::cli::register_import(app, &exit_code);
  phri::cli::register_export(app, &exit_code);
  phri::cli::register_serve(app, &exit_code);
  phri::cli::register_train(app, &exit_code);
  phri::cli::register_bench(app, &exit_code);
  phri::cli::register_reservoir(app, &exit_code);
  phri::cli::register_worker(app, &exit_code);
  phri::cli::register_baselines(app, &exit_code);
  phri::cli::register_backup(app, &exit_code);
  phri::cli::register_client(app, &exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  return exit_code;
}
