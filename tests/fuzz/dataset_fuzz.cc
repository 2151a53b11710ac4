// read_dataset (the dataset folder importer: manifest.json and its CSVs) on arbitrary files.
// The input is split at each line "@@@" into manifest.json, a.csv, b.csv and c.csv, written to
// a scratch folder. Whatever is accepted must be written back by write_dataset and read again
// to the same shape.
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "phri/dataset.h"

namespace {
namespace fs = std::filesystem;

fs::path g_scratch;

void remove_scratch() {
  std::error_code ec;
  fs::remove_all(g_scratch, ec);
}

const fs::path& scratch() {
  if (g_scratch.empty()) {
    const char* tmp = std::getenv("TMPDIR");
    g_scratch = fs::path(tmp ? tmp : "/tmp") / ("phri-dataset-fuzz-" + std::to_string(::getpid()));
    std::atexit(remove_scratch);
  }
  return g_scratch;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  const char* names[] = {"manifest.json", "a.csv", "b.csv", "c.csv"};
  const fs::path in = scratch() / "in";
  const fs::path out = scratch() / "out";
  std::error_code ec;
  fs::remove_all(scratch(), ec);
  fs::create_directories(in);
  size_t start = 0;
  for (const char* name : names) {
    if (start > input.size()) break;
    size_t sep = input.find("\n@@@\n", start);
    if (sep == std::string_view::npos) sep = input.size();
    std::ofstream(in / name, std::ios::binary)
        .write(input.data() + start, static_cast<std::streamsize>(sep - start));
    start = sep + 5;
  }
  phri::Result<phri::Dataset> ds = phri::read_dataset(in.string());
  if (!ds.ok()) return 0;
  if (!phri::write_dataset(*ds, out.string()).ok()) std::abort();
  phri::Result<phri::Dataset> again = phri::read_dataset(out.string());
  if (!again.ok() || again->trajectories.size() != ds->trajectories.size() ||
      again->obs_dim != ds->obs_dim || again->act_dim != ds->act_dim) {
    std::abort();
  }
  for (size_t i = 0; i < ds->trajectories.size(); ++i) {
    const phri::Trajectory& a = ds->trajectories[i];
    const phri::Trajectory& b = again->trajectories[i];
    if (a.obs.rows() != b.obs.rows() || a.obs != b.obs || a.act != b.act) std::abort();
  }
  return 0;
}
