// The phri subcommands. Each register_* adds one subcommand to the app; when it runs, its
// callback stores the process exit code in *exit_code (0 ok, 2 bad input, 1 other failure).
#pragma once

#include <CLI/CLI.hpp>

namespace phri::cli {

void register_simulate(CLI::App& app, int* exit_code);
void register_import(CLI::App& app, int* exit_code);
void register_export(CLI::App& app, int* exit_code);
void register_serve(CLI::App& app, int* exit_code);
void register_train(CLI::App& app, int* exit_code);
void register_bench(CLI::App& app, int* exit_code);
void register_reservoir(CLI::App& app, int* exit_code);
void register_worker(CLI::App& app, int* exit_code);
void register_baselines(CLI::App& app, int* exit_code);
void register_backup(CLI::App& app, int* exit_code);
// submit, list, show, wait, table, cancel, download: the client of a running server.
void register_client(CLI::App& app, int* exit_code);

}  // namespace phri::cli
