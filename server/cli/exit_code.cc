#include "cli/exit_code.h"

#include <iostream>

namespace phri::cli {

int exit_code_for(const Status& status) {
  if (status.ok()) return 0;
  std::cerr << "phri: " << status.message() << "\n";
  switch (status.code()) {
    case Status::Code::kInvalidArgument:
    case Status::Code::kNotFound:
      return 2;
    default:
      return 1;
  }
}

}  // namespace phri::cli
