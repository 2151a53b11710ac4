// How a subcommand turns a Status into a message on stderr and a process exit code.
#pragma once

#include "phri/status.h"

namespace phri::cli {

// 0 when ok; otherwise prints "phri: <message>" to stderr and returns 2 for bad input
// (invalid argument, not found) or 1 for any other failure.
int exit_code_for(const Status& status);

}  // namespace phri::cli
