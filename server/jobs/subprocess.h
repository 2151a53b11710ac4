// Running another program (sbatch, squeue, scancel, sacct) and collecting what it prints.
// Stateless; safe from several threads.
#pragma once

#include <string>
#include <vector>

#include "phri/status.h"

namespace phri::server {

struct CommandResult {
  int exit_code = 0;  // the program's exit status; 128 + N when signal N ended it
  std::string out;    // standard output
  std::string err;    // standard error
};

// Runs argv[0] (looked up in PATH) with the arguments, standard input from /dev/null, and
// waits at most timeout_s seconds (then kills it). IoError when it cannot be started or ran
// past the limit; a non-zero exit is a result, not an error.
Result<CommandResult> run_command(const std::vector<std::string>& argv, int timeout_s);

// The command line as one line for logs and error messages.
std::string describe_command(const std::vector<std::string>& argv);

}  // namespace phri::server
