#include "phri/job_data.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>

#include "phri/rng.h"
#include "scratch_dir.h"

namespace phri {
namespace {

namespace fs = std::filesystem;

Dataset random_dataset(int count, int steps) {
  Dataset d;
  d.name = "random";
  d.obs_dim = 4;
  d.act_dim = 2;
  Rng rng(11);
  const char* splits[3] = {"train", "val", "test"};
  for (int i = 0; i < count; ++i) {
    Trajectory t;
    t.file = "traj_" + std::to_string(i) + ".csv";
    t.split = splits[i % 3];
    t.labels = {{"motion", i % 2 ? "swing" : "rotate"}};
    t.obs = MatrixD(steps + i, d.obs_dim);
    t.act = MatrixD(steps + i, d.act_dim);
    for (Index k = 0; k < t.obs.size(); ++k) t.obs.data()[k] = 3 + 2 * rng.normal();
    for (Index k = 0; k < t.act.size(); ++k) t.act.data()[k] = -1 + 0.5 * rng.normal();
    d.trajectories.push_back(t);
  }
  d.normalization = *compute_normalization(d);
  return d;
}

// Every staged value against the z-score of the raw one, in float.
void expect_staged(const Dataset& d, const JobData& data) {
  ASSERT_EQ(data.trajectories().size(), d.trajectories.size());
  const Normalization& n = d.normalization;
  for (size_t i = 0; i < d.trajectories.size(); ++i) {
    const Trajectory& t = d.trajectories[i];
    EXPECT_EQ(data.trajectories()[i].split, t.split);
    EXPECT_EQ(data.trajectories()[i].labels, t.labels);
    ASSERT_EQ(data.trajectories()[i].steps, t.obs.rows());
    std::vector<float> got(static_cast<size_t>(t.obs.rows() * data.step_width()));
    ASSERT_TRUE(data.read(static_cast<int>(i), 0, static_cast<int>(t.obs.rows()), got.data()).ok());
    for (Index r = 0; r < t.obs.rows(); ++r) {
      const float* row = got.data() + r * data.step_width();
      for (Index k = 0; k < d.obs_dim; ++k) {
        ASSERT_EQ(row[k], static_cast<float>((t.obs(r, k) - n.obs_mean[k]) / n.obs_std[k]));
      }
      for (Index k = 0; k < d.act_dim; ++k) {
        ASSERT_EQ(row[d.obs_dim + k],
                  static_cast<float>((t.act(r, k) - n.act_mean[k]) / n.act_std[k]));
      }
    }
  }
}

TEST(JobData, StagedValuesAreTheZScoreInFloat) {
  testing::ScratchDir scratch("job-data-values");
  const Dataset d = random_dataset(5, 300);  // more than one write of rows per trajectory
  Result<JobData> data = stage_dataset(d, scratch.str());
  ASSERT_TRUE(data.ok()) << data.status().message();
  EXPECT_EQ(data->obs_dim(), 4);
  EXPECT_EQ(data->act_dim(), 2);
  expect_staged(d, *data);
  // A window inside a trajectory.
  std::vector<float> part(3 * 6);
  ASSERT_TRUE(data->read(2, 100, 3, part.data()).ok());
  const Normalization& n = d.normalization;
  EXPECT_EQ(part[6],
            static_cast<float>((d.trajectories[2].obs(101, 0) - n.obs_mean[0]) / n.obs_std[0]));
  EXPECT_EQ(split_indices(*data, "val"), (std::vector<int>{1, 4}));
}

TEST(JobData, TheScratchFileIsGoneOnceOpenAndCopiesShareIt) {
  testing::ScratchDir scratch("job-data-unlinked");
  const Dataset d = random_dataset(3, 20);
  std::optional<JobData> copy;
  {
    Result<JobData> data = stage_dataset(d, scratch.str());
    ASSERT_TRUE(data.ok()) << data.status().message();
    EXPECT_TRUE(fs::is_empty(scratch.path()));
    copy = *data;
  }
  expect_staged(d, *copy);
}

TEST(JobData, FolderStagedEqualsTheDatasetInMemory) {
  testing::ScratchDir scratch("job-data-scratch"), folder("job-data-folder");
  const Dataset d = random_dataset(6, 50);
  ASSERT_TRUE(write_dataset(d, folder.str()).ok());
  Result<Dataset> read = read_dataset(folder.str());
  ASSERT_TRUE(read.ok()) << read.status().message();
  Result<JobData> in_memory = stage_dataset(*read, scratch.str());
  Result<JobData> streamed = stage_dataset_folder(folder.str(), scratch.str());
  ASSERT_TRUE(in_memory.ok()) << in_memory.status().message();
  ASSERT_TRUE(streamed.ok()) << streamed.status().message();
  EXPECT_EQ(streamed->fingerprint(), in_memory->fingerprint());
  expect_staged(*read, *streamed);

  // Without a normalization in the manifest, the streamed one computes the same.
  const fs::path manifest = folder.path() / "manifest.json";
  nlohmann::json m = nlohmann::json::parse(std::ifstream(manifest));
  m.erase("normalization");
  std::ofstream(manifest) << m.dump();
  Result<Dataset> computed = read_dataset(folder.str());
  Result<JobData> streamed_computed = stage_dataset_folder(folder.str(), scratch.str());
  ASSERT_TRUE(computed.ok()) << computed.status().message();
  ASSERT_TRUE(streamed_computed.ok()) << streamed_computed.status().message();
  const Normalization& a = computed->normalization;
  const Normalization& b = streamed_computed->normalization();
  EXPECT_EQ(a.obs_mean, b.obs_mean);
  EXPECT_EQ(a.obs_std, b.obs_std);
  EXPECT_EQ(a.act_mean, b.act_mean);
  EXPECT_EQ(a.act_std, b.act_std);
  EXPECT_EQ(streamed_computed->fingerprint(),
            stage_dataset(*computed, scratch.str())->fingerprint());
  expect_staged(*computed, *streamed_computed);
  EXPECT_TRUE(fs::is_empty(scratch.path()));
}

TEST(JobData, DifferentDataDifferentFingerprint) {
  testing::ScratchDir scratch("job-data-fingerprint");
  Dataset d = random_dataset(3, 20);
  const uint64_t before = stage_dataset(d, scratch.str())->fingerprint();
  d.trajectories[1].act(7, 1) += 1e-9;
  EXPECT_NE(stage_dataset(d, scratch.str())->fingerprint(), before);
  d = random_dataset(3, 20);
  d.trajectories[2].split = "train";
  EXPECT_NE(stage_dataset(d, scratch.str())->fingerprint(), before);
}

TEST(JobData, BadInputIsRefusedByName) {
  testing::ScratchDir scratch("job-data-errors");
  Dataset d = random_dataset(3, 20);
  d.trajectories[1].act = MatrixD::Zero(20, 3);
  Result<JobData> shape = stage_dataset(d, scratch.str());
  ASSERT_FALSE(shape.ok());
  EXPECT_EQ(shape.status().code(), Status::Code::kInvalidArgument);
  EXPECT_NE(shape.status().message().find("trajectory 1"), std::string::npos);

  d = random_dataset(3, 20);
  d.normalization.obs_std[2] = 0;
  Result<JobData> std_zero = stage_dataset(d, scratch.str());
  ASSERT_FALSE(std_zero.ok());
  EXPECT_NE(std_zero.status().message().find("obs_std"), std::string::npos);
  d.normalization.obs_std = VectorD::Ones(3);
  Result<JobData> size = stage_dataset(d, scratch.str());
  ASSERT_FALSE(size.ok());
  EXPECT_NE(size.status().message().find("3 values, expected 4"), std::string::npos);

  Result<JobData> no_scratch =
      stage_dataset(random_dataset(3, 20), (scratch.path() / "missing").string());
  ASSERT_FALSE(no_scratch.ok());
  EXPECT_EQ(no_scratch.status().code(), Status::Code::kIoError);

  testing::ScratchDir folder("job-data-missing-csv");
  ASSERT_TRUE(write_dataset(random_dataset(3, 20), folder.str()).ok());
  fs::remove(folder.path() / "traj_2.csv");
  Result<JobData> missing = stage_dataset_folder(folder.str(), scratch.str());
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), Status::Code::kNotFound);
  EXPECT_NE(missing.status().message().find("traj_2.csv"), std::string::npos);
  EXPECT_TRUE(fs::is_empty(scratch.path()));
}

}  // namespace
}  // namespace phri
