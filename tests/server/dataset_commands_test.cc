// phri simulate / import / export, run as the built binary.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "phri_binary.h"

namespace {

namespace fs = std::filesystem;

using phri::testing::CommandResult;

// phri ARGS, its stdout and stderr together.
CommandResult run(const std::string& args) {
  return phri::testing::run_shell(phri::testing::phri_binary() + " " + args);
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class DatasetCommands : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("phri_dataset_commands_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override { fs::remove_all(root_); }
  std::string path(const char* name) const { return (root_ / name).string(); }
  fs::path root_;
};

TEST_F(DatasetCommands, SimulateImportExport) {
  const CommandResult sim =
      run("simulate --out " + path("rope") + " --seed 5 --per-condition 1,1,0 --steps 12");
  ASSERT_EQ(sim.code, 0) << sim.out;
  EXPECT_NE(sim.out.find("16 trajectories × 12 steps"), std::string::npos) << sim.out;
  EXPECT_NE(sim.out.find("swinging/fast/right"), std::string::npos) << sim.out;
  EXPECT_NE(sim.out.find("wrist period"), std::string::npos) << sim.out;
  EXPECT_TRUE(fs::exists(root_ / "rope" / "manifest.json"));
  EXPECT_TRUE(fs::exists(root_ / "rope" / "traj_015.csv"));

  const CommandResult imp = run("import " + path("rope"));
  ASSERT_EQ(imp.code, 0) << imp.out;
  EXPECT_NE(imp.out.find("16 trajectories: 8 train, 8 val, 0 test"), std::string::npos) << imp.out;
  EXPECT_NE(imp.out.find("motion=rotation speed=slow arm=left"), std::string::npos) << imp.out;

  const CommandResult exp = run("export --data " + path("rope") + " --out " + path("copy"));
  ASSERT_EQ(exp.code, 0) << exp.out;
  for (const auto& e : fs::directory_iterator(root_ / "rope")) {
    EXPECT_EQ(slurp(e.path()), slurp(root_ / "copy" / e.path().filename())) << e.path();
  }
  // Same seed, same bytes.
  ASSERT_EQ(
      run("simulate --quiet --out " + path("again") + " --seed 5 --per-condition 1,1,0 --steps 12")
          .code,
      0);
  EXPECT_EQ(slurp(root_ / "rope" / "traj_009.csv"), slurp(root_ / "again" / "traj_009.csv"));
}

TEST_F(DatasetCommands, SimulateTakesTheStance) {
  const std::string common = " --quiet --seed 5 --per-condition 1,0,0 --steps 8";
  const CommandResult random = run("simulate --out " + path("random") + common);
  ASSERT_EQ(random.code, 0) << random.out;
  EXPECT_NE(random.out.find("stance random"), std::string::npos) << random.out;
  const CommandResult arm = run("simulate --stance arm --out " + path("arm") + common);
  ASSERT_EQ(arm.code, 0) << arm.out;
  EXPECT_NE(arm.out.find("stance arm"), std::string::npos) << arm.out;
  EXPECT_NE(slurp(root_ / "random" / "traj_000.csv"), slurp(root_ / "arm" / "traj_000.csv"));
  ASSERT_EQ(run("simulate --stance centered --out " + path("centered") + common).code, 0);

  const CommandResult bad = run("simulate --stance sideways --out " + path("bad") + common);
  EXPECT_EQ(bad.code, 2) << bad.out;
  EXPECT_NE(bad.out.find("--stance"), std::string::npos) << bad.out;
  EXPECT_FALSE(fs::exists(root_ / "bad" / "manifest.json"));
}

TEST_F(DatasetCommands, BadInputExitsWithTwoAndSaysWhere) {
  ASSERT_EQ(run("simulate --quiet --out " + path("rope") + " --per-condition 1,0,0 --steps 5").code,
            0);
  // Break one value of one row.
  const fs::path csv = root_ / "rope" / "traj_003.csv";
  std::string text = slurp(csv);
  const size_t row3 = text.find('\n', text.find('\n', text.find('\n') + 1) + 1) + 1;
  const size_t comma = text.find(',', row3);
  text.replace(row3, comma - row3, "oops");
  std::ofstream(csv, std::ios::binary) << text;
  const CommandResult imp = run("import " + path("rope"));
  EXPECT_EQ(imp.code, 2);
  EXPECT_NE(imp.out.find("traj_003.csv: row 4, column o0: 'oops' is not a number"),
            std::string::npos)
      << imp.out;
  EXPECT_EQ(run("export --data " + path("rope") + " --out " + path("copy")).code, 2);

  const CommandResult steps = run("simulate --out " + path("x") + " --steps 1");
  EXPECT_EQ(steps.code, 2);
  EXPECT_NE(steps.out.find("steps"), std::string::npos) << steps.out;
  const CommandResult train = run("simulate --out " + path("x") + " --per-condition 0,1,1");
  EXPECT_EQ(train.code, 2);
  EXPECT_NE(train.out.find("train"), std::string::npos) << train.out;
  EXPECT_EQ(run("simulate --out " + path("x") + " --per-condition 1,2").code, 2);
  EXPECT_EQ(run("simulate --out " + path("rope")).code, 2);  // not empty
  EXPECT_EQ(run("import " + path("missing")).code, 2);
  EXPECT_EQ(run("simulate").code, 2);  // --out is required
}

}  // namespace
