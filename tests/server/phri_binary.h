// The phri binary that the server tests start: the build tree's own, found from the test
// executable's path (<build>/tests/<test> → <build>/phri), so that no checkout path is compiled
// into the tests.
#pragma once

#include <filesystem>
#include <string>
#include <system_error>

namespace phri::testing {

inline std::string phri_binary() {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  return (self.parent_path().parent_path() / "phri").string();
}

}  // namespace phri::testing
