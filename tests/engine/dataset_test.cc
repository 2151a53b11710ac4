#include "phri/dataset.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

namespace phri {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// A fresh folder under the test temp dir, removed at the end of the test.
class DatasetFolder : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("phri_dataset_test_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  void write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name, std::ios::binary) << text;
  }
  // obs_dim 2, act_dim 1: one train, one val trajectory.
  json manifest() const {
    return {{"name", "tiny"},
            {"dt", 0.1},
            {"obs_dim", 2},
            {"act_dim", 1},
            {"trajectories",
             {{{"file", "t0.csv"},
               {"split", "train"},
               {"labels", {{"motion", "rotation"}, {"arm", "left"}, {"speed", "slow"}}}},
              {{"file", "t1.csv"}, {"split", "val"}, {"labels", {{"task", "other"}}}}}}};
  }
  void write_good(const json& m) {
    write("manifest.json", m.dump());
    write("t0.csv", "o0,o1,a0\n1,2,0.5\n3,4,-0.5\n5,6,1.5\n");
    write("t1.csv", "o0,o1,a0\r\n0.25,1e-3,7\r\n-2,+3,8\r\n");
  }
  std::string error() const {
    auto r = read_dataset(dir_.string());
    EXPECT_FALSE(r.ok());
    return r.ok() ? "" : r.status().message();
  }

  fs::path dir_;
};

TEST_F(DatasetFolder, ReadsGoodFolderAndComputesNormalization) {
  write_good(manifest());
  auto r = read_dataset(dir_.string());
  ASSERT_TRUE(r.ok()) << r.status().message();
  const Dataset& d = *r;
  EXPECT_EQ(d.name, "tiny");
  EXPECT_EQ(d.obs_dim, 2);
  EXPECT_EQ(d.act_dim, 1);
  ASSERT_EQ(d.trajectories.size(), 2u);
  EXPECT_EQ(d.trajectories[0].obs.rows(), 3);
  EXPECT_EQ(d.trajectories[1].obs(0, 1), 1e-3);
  EXPECT_EQ(d.trajectories[1].obs(1, 1), 3.0);
  EXPECT_EQ(d.trajectories[0].labels.at("arm"), "left");
  EXPECT_EQ(d.trajectories[1].labels.at("task"), "other");
  // Training split only: obs columns {1,3,5} and {2,4,6}, action {0.5,-0.5,1.5}.
  EXPECT_DOUBLE_EQ(d.normalization.obs_mean[0], 3.0);
  EXPECT_DOUBLE_EQ(d.normalization.obs_mean[1], 4.0);
  EXPECT_DOUBLE_EQ(d.normalization.obs_std[0], std::sqrt(8.0 / 3.0));
  EXPECT_DOUBLE_EQ(d.normalization.act_mean[0], 0.5);
  EXPECT_DOUBLE_EQ(d.normalization.act_std[0], std::sqrt(2.0 / 3.0));
  EXPECT_EQ(split_indices(d, "val"), std::vector<int>{1});
  EXPECT_TRUE(split_indices(d, "test").empty());
}

// One trajectory read on its own from the header of a streamed read: the values read_dataset
// gives; an index past the end and a file gone since are errors.
TEST_F(DatasetFolder, ReadsOneTrajectoryFromTheHeader) {
  write_good(manifest());
  auto whole = read_dataset(dir_.string());
  ASSERT_TRUE(whole.ok()) << whole.status().message();
  auto header = read_dataset_streamed(
      dir_.string(), [](const Dataset&, size_t, const Trajectory&) { return Status::Ok(); });
  ASSERT_TRUE(header.ok()) << header.status().message();
  EXPECT_EQ(header->trajectories[1].obs.rows(), 0);  // no values in the header
  auto one = read_trajectory(dir_.string(), *header, 1);
  ASSERT_TRUE(one.ok()) << one.status().message();
  EXPECT_EQ(one->file, "t1.csv");
  EXPECT_EQ(one->split, "val");
  EXPECT_EQ(one->obs, whole->trajectories[1].obs);
  EXPECT_EQ(one->act, whole->trajectories[1].act);
  EXPECT_EQ(read_trajectory(dir_.string(), *header, 2).status().code(),
            Status::Code::kInvalidArgument);
  fs::remove(dir_ / "t1.csv");
  EXPECT_EQ(read_trajectory(dir_.string(), *header, 1).status().code(), Status::Code::kNotFound);
}

// A streamed read may leave a missing normalization uncomputed; the sink still sees every
// trajectory, and the files are still validated.
TEST_F(DatasetFolder, StreamedReadCanLeaveTheNormalizationEmpty) {
  write_good(manifest());
  std::vector<Index> steps;
  auto header = read_dataset_streamed(
      dir_.string(),
      [&](const Dataset&, size_t, const Trajectory& t) {
        steps.push_back(t.obs.rows());
        return Status::Ok();
      },
      MissingNormalization::kLeaveEmpty);
  ASSERT_TRUE(header.ok()) << header.status().message();
  EXPECT_EQ(header->normalization.obs_mean.size(), 0);
  EXPECT_EQ(steps, (std::vector<Index>{3, 2}));
  write("t1.csv", "o0,o1,a0\n1,x,2\n3,4,5\n");
  EXPECT_FALSE(read_dataset_streamed(
                   dir_.string(),
                   [](const Dataset&, size_t, const Trajectory&) { return Status::Ok(); },
                   MissingNormalization::kLeaveEmpty)
                   .ok());
}

TEST_F(DatasetFolder, ConstantColumnGetsUnitStd) {
  write_good(manifest());
  write("t0.csv", "o0,o1,a0\n1,2,0.5\n1,4,0.5\n");
  auto r = read_dataset(dir_.string());
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->normalization.obs_std[0], 1.0);
  EXPECT_EQ(r->normalization.act_std[0], 1.0);
}

TEST_F(DatasetFolder, ManifestNormalizationIsKept) {
  json m = manifest();
  m["normalization"] = {
      {"obs_mean", {1, 2}}, {"obs_std", {3, 4}}, {"act_mean", {5}}, {"act_std", {6}}};
  write_good(m);
  auto r = read_dataset(dir_.string());
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->normalization.obs_std[1], 4.0);
  EXPECT_EQ(r->normalization.act_mean[0], 5.0);
}

TEST_F(DatasetFolder, WriteThenReadIsExact) {
  Dataset d;
  d.name = "round";
  d.dt = 1.0 / 30.0;
  d.obs_dim = 3;
  d.act_dim = 2;
  for (int i = 0; i < 3; ++i) {
    Trajectory t;
    t.file = "traj_" + std::to_string(i) + ".csv";
    t.split = i == 0 ? "train" : (i == 1 ? "val" : "test");
    t.labels = {{"motion", "swinging"}, {"arm", "right"}};
    t.obs = MatrixD::Random(5, 3) * 1e3;
    t.act = MatrixD::Random(5, 2) * 1e-7;
    t.obs(0, 0) = 1.0 / 3.0;
    t.obs(1, 0) = -0.0;
    t.obs(2, 0) = 5e-310;  // subnormal
    d.trajectories.push_back(t);
  }
  const fs::path out = dir_ / "out";
  ASSERT_TRUE(write_dataset(d, out.string()).ok());
  for (const auto& e : fs::directory_iterator(out)) {
    EXPECT_NE(e.path().extension(), ".tmp") << e.path();
  }
  auto r = read_dataset(out.string());
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->dt, d.dt);
  ASSERT_EQ(r->trajectories.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(r->trajectories[i].obs, d.trajectories[i].obs);
    EXPECT_EQ(r->trajectories[i].act, d.trajectories[i].act);
    EXPECT_EQ(r->trajectories[i].labels, d.trajectories[i].labels);
    EXPECT_EQ(r->trajectories[i].split, d.trajectories[i].split);
  }
  auto n = compute_normalization(d);
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(r->normalization.obs_mean, n->obs_mean);  // written by write_dataset, read back
  EXPECT_EQ(r->normalization.act_std, n->act_std);
}

TEST_F(DatasetFolder, WriteRefusesUnsafeFileName) {
  Dataset d;
  d.obs_dim = 1;
  d.act_dim = 1;
  Trajectory t;
  t.file = "../escape.csv";
  t.split = "train";
  t.obs = MatrixD::Zero(2, 1);
  t.act = MatrixD::Zero(2, 1);
  d.trajectories.push_back(t);
  EXPECT_FALSE(write_dataset(d, (dir_ / "w").string()).ok());
  EXPECT_FALSE(fs::exists(dir_ / "escape.csv"));
}

// --- every error class, with the message naming file, row and column ---------------------------

void expect_contains(const std::string& msg, std::initializer_list<const char*> parts) {
  for (const char* p : parts) EXPECT_NE(msg.find(p), std::string::npos) << msg << " lacks " << p;
}

TEST_F(DatasetFolder, MissingFolderAndManifest) {
  auto r = read_dataset((dir_ / "nope").string());
  EXPECT_EQ(r.status().code(), Status::Code::kNotFound);
  expect_contains(error(), {"manifest.json", "not found"});
}

TEST_F(DatasetFolder, BadJson) {
  write("manifest.json", "{\"name\": ");
  expect_contains(error(), {"manifest.json", "JSON"});
}

TEST_F(DatasetFolder, UnknownManifestKey) {
  json m = manifest();
  m["colour"] = "blue";
  write_good(m);
  expect_contains(error(), {"manifest.json", "unknown key 'colour'"});
}

TEST_F(DatasetFolder, UnknownTrajectoryKey) {
  json m = manifest();
  m["trajectories"][1]["weight"] = 1;
  write_good(m);
  expect_contains(error(), {"trajectories[1]", "unknown key 'weight'"});
}

TEST_F(DatasetFolder, BadScalars) {
  json m = manifest();
  m["dt"] = -1;
  write_good(m);
  expect_contains(error(), {"dt"});
  m = manifest();
  m["obs_dim"] = 2.5;
  write_good(m);
  expect_contains(error(), {"obs_dim", "integer"});
  m = manifest();
  m.erase("act_dim");
  write_good(m);
  expect_contains(error(), {"act_dim", "missing"});
  m = manifest();
  m["trajectories"] = json::array();
  write_good(m);
  expect_contains(error(), {"no trajectories"});
}

TEST_F(DatasetFolder, BadOrMissingSplit) {
  json m = manifest();
  m["trajectories"][1]["split"] = "validation";
  write_good(m);
  expect_contains(error(), {"trajectories[1]", "t1.csv", "'validation'"});
  m["trajectories"][1].erase("split");
  write_good(m);
  expect_contains(error(), {"trajectories[1]", "split is missing"});
}

TEST_F(DatasetFolder, NoTrainingTrajectory) {
  json m = manifest();
  m["trajectories"][0]["split"] = "test";
  write_good(m);
  expect_contains(error(), {"train"});
}

TEST_F(DatasetFolder, LabelsMustBeObjectOfStrings) {
  json m = manifest();
  m["trajectories"][0]["labels"] = json::array({"rotation"});
  write_good(m);
  expect_contains(error(), {"t0.csv", "labels must be an object"});
  m["trajectories"][0]["labels"] = {{"speed", 1.2}};
  write_good(m);
  expect_contains(error(), {"t0.csv", "label 'speed'", "string"});
}

TEST_F(DatasetFolder, UnsafeOrDuplicateFileNames) {
  for (const char* bad : {"../t0.csv", "sub/t0.csv", "..", "a\\b.csv", ""}) {
    json m = manifest();
    m["trajectories"][0]["file"] = bad;
    write_good(m);
    expect_contains(error(), {"trajectories[0]", "file name"});
  }
  json m = manifest();
  m["trajectories"][1]["file"] = "t0.csv";
  write_good(m);
  expect_contains(error(), {"trajectories[1]", "listed twice"});
}

TEST_F(DatasetFolder, MissingCsvFile) {
  write_good(manifest());
  fs::remove(dir_ / "t1.csv");
  auto r = read_dataset(dir_.string());
  EXPECT_EQ(r.status().code(), Status::Code::kNotFound);
  expect_contains(error(), {"t1.csv", "not found"});
}

TEST_F(DatasetFolder, SymbolicLinksAreRefused) {
  write_good(manifest());
  write("outside.csv", "o0,o1,a0\n1,2,3\n3,4,5\n");
  fs::remove(dir_ / "t1.csv");
  fs::create_symlink(dir_ / "outside.csv", dir_ / "t1.csv");
  expect_contains(error(), {"t1.csv", "symbolic link"});
}

TEST_F(DatasetFolder, HeaderErrors) {
  write_good(manifest());
  write("t0.csv", "o0,o1\n1,2\n3,4\n");
  expect_contains(error(), {"t0.csv", "row 1", "missing column 'a0'"});
  write("t0.csv", "o0,o1,a0,a1\n1,2,3,4\n3,4,5,6\n");
  expect_contains(error(), {"t0.csv", "row 1", "extra column 'a1'"});
  write("t0.csv", "o1,o0,a0\n1,2,3\n3,4,5\n");
  expect_contains(error(), {"t0.csv", "row 1", "'o1' is out of order", "position 1"});
  write("t0.csv", "x,o1,a0\n1,2,3\n3,4,5\n");
  expect_contains(error(), {"t0.csv", "row 1", "unexpected column 'x'", "expected 'o0'"});
  write("t0.csv", "");
  expect_contains(error(), {"t0.csv", "empty"});
}

TEST_F(DatasetFolder, RowErrors) {
  write_good(manifest());
  write("t0.csv", "o0,o1,a0\n1,2,3\n3,4\n");
  expect_contains(error(), {"t0.csv", "row 3", "2 fields, expected 3"});
  write("t0.csv", "o0,o1,a0\n1,2,3\n3,abc,5\n");
  expect_contains(error(), {"t0.csv", "row 3", "column o1", "'abc' is not a number"});
  write("t0.csv", "o0,o1,a0\n1,2,3\n3,4,nan\n");
  expect_contains(error(), {"t0.csv", "row 3", "column a0", "not finite"});
  write("t0.csv", "o0,o1,a0\n1,2,inf\n3,4,5\n");
  expect_contains(error(), {"t0.csv", "row 2", "column a0", "not finite"});
  write("t0.csv", "o0,o1,a0\n1,2,1e999\n3,4,5\n");
  expect_contains(error(), {"t0.csv", "row 2", "column a0", "out of range"});
  write("t0.csv", "o0,o1,a0\n1,,3\n3,4,5\n");
  expect_contains(error(), {"t0.csv", "row 2", "column o1", "not a number"});
  write("t0.csv", "o0,o1,a0\n1,2,3\n\n3,4,5\n");
  expect_contains(error(), {"t0.csv", "row 3", "empty line"});
}

TEST_F(DatasetFolder, TooFewSteps) {
  write_good(manifest());
  write("t1.csv", "o0,o1,a0\n1,2,3\n");
  expect_contains(error(), {"t1.csv", "1 step", "at least 2"});
}

TEST_F(DatasetFolder, BadNormalization) {
  json m = manifest();
  m["normalization"] = {
      {"obs_mean", {1, 2, 3}}, {"obs_std", {3, 4}}, {"act_mean", {5}}, {"act_std", {6}}};
  write_good(m);
  expect_contains(error(), {"normalization.obs_mean", "3 values, expected 2"});
  m["normalization"]["obs_mean"] = {1, 2};
  m["normalization"]["act_std"] = {0};
  write_good(m);
  expect_contains(error(), {"normalization.act_std[0]", "positive"});
  m["normalization"]["act_std"] = {1};
  m["normalization"]["obs_std"] = {1, -2};
  write_good(m);
  expect_contains(error(), {"normalization.obs_std[1]", "positive"});
  m["normalization"]["obs_std"] = {1, 2};
  m["normalization"].erase("act_mean");
  write_good(m);
  expect_contains(error(), {"normalization.act_mean", "missing"});
  m["normalization"]["act_mean"] = {0};
  m["normalization"]["extra"] = {0};
  write_good(m);
  expect_contains(error(), {"normalization", "unknown key 'extra'"});
}

}  // namespace
}  // namespace phri
