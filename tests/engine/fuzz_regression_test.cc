// Inputs the fuzz targets (tests/fuzz) or their invariant checks showed mishandled, kept as
// plain tests; each input is also in the target's committed corpus.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "phri/checkpoint.h"
#include "phri/dataset.h"

namespace phri {
namespace {

std::string safetensors_with_header(const std::string& header) {
  std::string text = header;
  text.append((8 - text.size() % 8) % 8, ' ');
  const uint64_t n = text.size();
  std::string out(8, '\0');
  std::memcpy(out.data(), &n, 8);
  return out + text;
}

// A shape whose element count wraps to 0 in 64 bits ([2^40, 2^24]) was taken as an empty
// tensor, and SafeTensor::numel() then overflowed.
TEST(FuzzRegression, SafetensorsShapeProductMustNotWrap) {
  const std::string wraps = safetensors_with_header(
      R"({"t":{"dtype":"U8","shape":[1099511627776,16777216],"data_offsets":[0,0]}})");
  Result<SafetensorsFile> file = decode_safetensors(wraps);
  ASSERT_FALSE(file.ok());
  EXPECT_NE(file.status().message().find("shape too large"), std::string::npos)
      << file.status().message();
  // A zero dimension first keeps the count at 0 whatever follows.
  const std::string empty = safetensors_with_header(
      R"({"t":{"dtype":"F32","shape":[0,1099511627776],"data_offsets":[0,0]}})");
  Result<SafetensorsFile> zero = decode_safetensors(empty);
  ASSERT_TRUE(zero.ok()) << zero.status().message();
  EXPECT_EQ(zero->tensors[0].numel(), 0);
}

// A manifest number beyond double (1e999) threw out of read_dataset instead of failing.
TEST(FuzzRegression, DatasetManifestNumberOverflowIsAnError) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "phri-fuzz-regression-manifest";
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "manifest.json")
      << R"({"name":"x","dt":1e999,"obs_dim":2,"act_dim":1,"trajectories":[]})";
  Result<Dataset> ds = read_dataset(dir.string());
  ASSERT_FALSE(ds.ok());
  EXPECT_EQ(ds.status().code(), Status::Code::kInvalidArgument);
  EXPECT_NE(ds.status().message().find("out of range"), std::string::npos);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace phri
