// A test's own folder on disk: fresh and empty when made, removed with all it holds when it goes
// out of scope, so that no test leaves anything behind in the temporary folder.
#pragma once

#include <stdlib.h>

#include <filesystem>
#include <stdexcept>
#include <string>
#include <system_error>

namespace phri::testing {

class ScratchDir {
 public:
  // A new folder "phri-<stem>-XXXXXX" under the temporary folder ($TMPDIR, else /tmp), unique
  // among every process and test that makes one at the same time.
  explicit ScratchDir(const std::string& stem) {
    std::string pattern =
        (std::filesystem::temp_directory_path() / ("phri-" + stem + "-XXXXXX")).string();
    if (::mkdtemp(pattern.data()) == nullptr) {
      throw std::runtime_error("cannot make a scratch folder from " + pattern);
    }
    path_ = pattern;
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::string str() const { return path_.string(); }
  // PATH/name, for a file inside this folder.
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  // PATH/name made as a folder (with its parents), for a test that needs several.
  std::string folder(const std::string& name) const {
    std::filesystem::create_directories(path_ / name);
    return file(name);
  }

 private:
  std::filesystem::path path_;
};

}  // namespace phri::testing
