// The phri binary that the server tests start: the build tree's own, found from the test
// executable's path (<build>/tests/<test> → <build>/phri), so that no checkout path is compiled
// into the tests; and a shell command run to its end with what it printed.
#pragma once

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <system_error>

namespace phri::testing {

inline std::string phri_binary() {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  return (self.parent_path().parent_path() / "phri").string();
}

// How a command exited (its exit status, -1 when it did not exit normally) and what it printed.
struct CommandResult {
  int code = -1;
  std::string out;  // stdout, and stderr too when no err_file was given
  std::string err;  // stderr, when an err_file was given
};

// Runs command through /bin/sh to its end: stderr goes to err_file (then read back into err)
// or, when err_file is empty, into out with stdout.
inline CommandResult run_shell(const std::string& command, const std::string& err_file = "") {
  const std::string cmd = command + (err_file.empty() ? " 2>&1" : " 2>" + err_file);
  CommandResult r;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = ::pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (!err_file.empty()) {
    std::ifstream in(err_file);
    std::stringstream e;
    e << in.rdbuf();
    r.err = e.str();
  }
  return r;
}

}  // namespace phri::testing
