// phri train and phri bench as a user runs them: outputs, bad input, and a run killed with
// SIGKILL after its first epoch and resumed, which must end exactly like an uninterrupted run.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "engine/periodic_dataset.h"
#include "phri/checkpoint.h"
#include "phri/dataset.h"
#include "phri/resume_state.h"
#include "phri/trainer.h"
#include "phri_binary.h"
#include "scratch_dir.h"

namespace phri {
namespace {

namespace fs = std::filesystem;

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct RunResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr
};

std::string quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

RunResult run_phri(const std::vector<std::string>& args) {
  std::string cmd = quote(phri::testing::phri_binary());
  for (const std::string& a : args) cmd += " " + quote(a);
  const phri::testing::CommandResult c = phri::testing::run_shell(cmd);
  return {c.code, c.out};
}

pid_t spawn_phri(const std::vector<std::string>& args) {
  std::vector<std::string> all = {phri::testing::phri_binary()};
  all.insert(all.end(), args.begin(), args.end());
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::vector<char*> argv;
    for (std::string& a : all) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return pid;
}

// Runs phri with args, sends it sig as soon as the resume state file appears (after its first
// epoch) and returns its wait status; -1 when it did not start or the file never appeared.
int signal_once_saved(const std::vector<std::string>& args, const std::string& state, int sig) {
  const pid_t pid = spawn_phri(args);
  if (pid <= 0) return -1;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (!fs::exists(state) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  const bool saved = fs::exists(state);
  ::kill(pid, saved ? sig : SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return saved ? status : -1;
}

// A small dataset folder (train 8, val 2, test 2 trajectories) written into dir.
std::string write_small_dataset(const std::string& dir, int steps) {
  const Dataset d = testing::periodic_dataset(8, 2, 2, steps, 11);
  EXPECT_TRUE(write_dataset(d, dir).ok());
  return dir;
}

const std::vector<std::string> kSmall = {"--preset", "smoke",    "--set",  "n_rc=24",
                                         "--set",    "hidden=8", "--set",  "batch=4",
                                         "--set",    "lr=0.003", "--quiet"};

std::vector<std::string> with(std::vector<std::string> base, const std::vector<std::string>& more) {
  base.insert(base.end(), more.begin(), more.end());
  return base;
}

// metrics.json without the wall times, which differ from run to run.
nlohmann::json without_seconds(nlohmann::json m) {
  for (nlohmann::json& e : m["epochs"]) e.erase("seconds");
  return m;
}

TEST(TrainCli, WritesMetricsLatentsAndCheckpoint) {
  const testing::ScratchDir scratch("train-cli");
  const std::string data = write_small_dataset(scratch.folder("data"), 20);
  const std::string out = scratch.folder("out");
  RunResult r = run_phri(with({"train", "--data", data, "--flags", "+D-A+C", "--seed", "4", "--set",
                               "epochs=2", "--out", out},
                              kSmall));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json m = nlohmann::json::parse(read_text(out + "/metrics.json"));
  EXPECT_EQ(m["config"]["flags"], "+D-A+C");
  EXPECT_EQ(m["config"]["seed"], 4);
  EXPECT_EQ(m["config"]["epochs"], 2);
  EXPECT_EQ(m["config"]["n_rc"], 24);
  ASSERT_EQ(m["epochs"].size(), 2u);
  EXPECT_EQ(m["epochs"][0]["epoch"], 1);
  for (const char* key : {"obs_mse", "action_mse", "policy_mse"}) {
    EXPECT_TRUE(m["epochs"][1]["val"][key].is_number()) << key;
    EXPECT_TRUE(m["test"][key].is_number()) << key;
  }
  EXPECT_TRUE(m["epochs"][1]["loss"].is_number());

  const std::string csv = read_text(out + "/latent.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "trajectory,split,arm,motion,speed,step,s0,s1,s2");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 12 * 19);

  Result<SafetensorsFile> ckpt = read_safetensors(out + "/checkpoint.safetensors");
  ASSERT_TRUE(ckpt.ok()) << ckpt.status().message();
  EXPECT_EQ(ckpt->metadata.at("format"), "phri-checkpoint/1");
  EXPECT_NE(ckpt->find("dec.6.weight"), nullptr);
  EXPECT_NE(ckpt->find("rc_a.gamma.imag"), nullptr);
}

TEST(TrainCli, SetsTheStateDimension) {
  const testing::ScratchDir scratch("train-cli-state-dim");
  const std::string data = write_small_dataset(scratch.folder("data"), 20);
  const std::string out = scratch.folder("out");
  RunResult r =
      run_phri(with({"train", "--data", data, "--set", "state_dim=6", "--out", out}, kSmall));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json m = nlohmann::json::parse(read_text(out + "/metrics.json"));
  EXPECT_EQ(m["config"]["state_dim"], 6);
  EXPECT_TRUE(m["test"]["obs_mse"].is_number());
  const std::string csv = read_text(out + "/latent.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "trajectory,split,arm,motion,speed,step,s0,s1,s2,s3,s4,s5");
  Result<SafetensorsFile> ckpt = read_safetensors(out + "/checkpoint.safetensors");
  ASSERT_TRUE(ckpt.ok()) << ckpt.status().message();
  const SafeTensor* enc = ckpt->find("enc_s.6.weight");
  ASSERT_NE(enc, nullptr);
  EXPECT_EQ(enc->shape, (std::vector<int64_t>{12, 8}));  // μ and σ of the 6-D state; hidden 8

  RunResult wide =
      run_phri(with({"train", "--data", data, "--set", "state_dim=33", "--out", out}, kSmall));
  EXPECT_EQ(wide.exit_code, 2) << wide.output;
  EXPECT_NE(wide.output.find("state_dim"), std::string::npos) << wide.output;
}

TEST(TrainCli, BadInputExitsWithCodeTwo) {
  const testing::ScratchDir scratch("train-cli-bad");
  const std::string data = write_small_dataset(scratch.folder("data"), 10);
  const std::string out = scratch.folder("out");
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--flags", "+D+X+C"}, "flags"}, {{"--set", "bogus=1"}, "bogus"},
      {{"--set", "lr=-1"}, "lr"},       {{"--set", "epochs=zero"}, "epochs"},
      {{"--preset", "huge"}, "preset"}, {{"--threads", "0"}, "threads"},
  };
  for (const auto& [extra, word] : cases) {
    RunResult r = run_phri(with({"train", "--data", data, "--out", out, "--quiet"}, extra));
    EXPECT_EQ(r.exit_code, 2) << extra[1] << ": " << r.output;
    EXPECT_NE(r.output.find(word), std::string::npos) << r.output;
  }
  RunResult missing = run_phri({"train", "--data", out + "/nowhere", "--out", out});
  EXPECT_EQ(missing.exit_code, 2) << missing.output;
  RunResult no_data = run_phri({"train", "--out", out});
  EXPECT_EQ(no_data.exit_code, 2) << no_data.output;
}

TEST(TrainCli, KilledAfterFirstEpochAndResumedMatchesUninterrupted) {
  const testing::ScratchDir scratch("train-cli-resume");
  const std::string data = write_small_dataset(scratch.folder("data"), 120);
  const std::vector<std::string> job = with(
      {"train", "--data", data, "--flags", "+D+A+C", "--seed", "9", "--set", "epochs=4"}, kSmall);
  const std::string full = scratch.folder("full");
  RunResult r = run_phri(with(job, {"--out", full}));
  ASSERT_EQ(r.exit_code, 0) << r.output;

  const std::string cut = scratch.folder("cut");
  const std::string state = cut + "/" + kResumeStateFile;
  ASSERT_NE(signal_once_saved(with(job, {"--out", cut}), state, SIGKILL), -1);
  Result<ResumeState> saved = read_resume_state(state);
  ASSERT_TRUE(saved.ok()) << saved.status().message();
  EXPECT_LT(saved->epoch, 4) << "the run ended before it was killed";

  RunResult resumed = run_phri(with(job, {"--out", cut, "--resume", "--threads", "2"}));
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  const nlohmann::json a = nlohmann::json::parse(read_text(full + "/metrics.json"));
  const nlohmann::json b = nlohmann::json::parse(read_text(cut + "/metrics.json"));
  EXPECT_EQ(without_seconds(a), without_seconds(b));
  EXPECT_EQ(read_text(full + "/latent.csv"), read_text(cut + "/latent.csv"));
  EXPECT_EQ(read_text(full + "/checkpoint.safetensors"),
            read_text(cut + "/checkpoint.safetensors"));
}

TEST(TrainCli, SigtermStopsBetweenStepsAndTheRunResumes) {
  const testing::ScratchDir scratch("train-cli-sigterm");
  const std::string data = write_small_dataset(scratch.folder("data"), 120);
  const std::string out = scratch.folder("out");
  const std::vector<std::string> job = with(
      {"train", "--data", data, "--flags", "+D+A+C", "--seed", "2", "--set", "epochs=4"}, kSmall);
  const std::string state = out + "/" + kResumeStateFile;
  const int status = signal_once_saved(with(job, {"--out", out}), state, SIGTERM);
  ASSERT_NE(status, -1);
  // Ended by itself, not by the signal: exit code 1, its state in order.
  ASSERT_TRUE(WIFEXITED(status)) << "ended by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 1);
  Result<ResumeState> saved = read_resume_state(state);
  ASSERT_TRUE(saved.ok()) << saved.status().message();
  EXPECT_LT(saved->epoch, 4) << "the run ended before the signal";
  RunResult resumed = run_phri(with(job, {"--out", out, "--resume"}));
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_EQ(nlohmann::json::parse(read_text(out + "/metrics.json"))["epochs"].size(), 4u);
}

TEST(BenchCli, PrintsOneJsonLine) {
  RunResult r = run_phri({"bench", "--preset", "smoke", "--seconds", "0.2"});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ASSERT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  const nlohmann::json j = nlohmann::json::parse(r.output);
  for (const char* key : {"sample_steps_per_s", "ms_per_step", "flop_per_sample_step",
                          "achieved_gflops", "gemm_gflops", "efficiency", "peak_rss_mb"}) {
    ASSERT_TRUE(j.contains(key)) << key;
    EXPECT_GT(j[key].get<double>(), 0) << key;
  }
  EXPECT_EQ(run_phri({"bench", "--preset", "huge"}).exit_code, 2);
  EXPECT_EQ(run_phri({"bench", "--flags", "DAC"}).exit_code, 2);
  EXPECT_EQ(run_phri({"bench", "--seconds", "-1"}).exit_code, 2);
}

TEST(BenchCli, StepsSetsTheTrajectoryLength) {
  RunResult r = run_phri({"bench", "--preset", "smoke", "--seconds", "0.2", "--steps", "50"});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["trajectory_steps"].get<int>(), 50);
  EXPECT_GT(j["data_rss_mb"].get<double>(), 0);
  for (const char* bad : {"0", "1", "-5", "100001", "many"}) {
    RunResult refused = run_phri({"bench", "--preset", "smoke", "--steps", bad});
    EXPECT_EQ(refused.exit_code, 2) << bad;
    EXPECT_NE(refused.output.find("--steps"), std::string::npos) << refused.output;
  }
}

TEST(BenchCli, DataSplitsARealJobsEpochs) {
  const testing::ScratchDir scratch("bench-cli");
  const std::string data = write_small_dataset(scratch.folder("data"), 20);
  const std::string tmp = scratch.folder("tmp");
  const phri::testing::CommandResult c =
      phri::testing::run_shell("TMPDIR=" + quote(tmp) + " " + quote(phri::testing::phri_binary()) +
                               " bench --preset smoke --data " + quote(data) + " --epochs 3");
  ASSERT_EQ(c.code, 0) << c.out;
  const nlohmann::json j = nlohmann::json::parse(c.out);
  EXPECT_EQ(j["train_trajectories"].get<int>(), 8);
  EXPECT_EQ(j["val_trajectories"].get<int>(), 2);
  EXPECT_EQ(j["steps_per_epoch"].get<long>(), 19);  // one batch of 8 × (20 − 1) steps
  ASSERT_EQ(j["epochs"].size(), 3u);
  for (size_t e = 0; e < 3; ++e) {
    const nlohmann::json& epoch = j["epochs"][e];
    EXPECT_EQ(epoch["epoch"].get<int>(), static_cast<int>(e) + 1);
    EXPECT_GT(epoch["train_seconds"].get<double>(), 0);
    EXPECT_GT(epoch["outside_seconds"].get<double>(), 0);
    EXPECT_NEAR(epoch["seconds"].get<double>(),
                epoch["train_seconds"].get<double>() + epoch["outside_seconds"].get<double>(),
                1e-6);
  }
  const double share = j["outside_share"].get<double>();
  EXPECT_GT(share, 0);
  EXPECT_LT(share, 1);
  // The staged data and the resume state's folder are gone with the run.
  EXPECT_TRUE(fs::is_empty(tmp)) << tmp;

  for (const std::vector<std::string>& bad : {std::vector<std::string>{"--epochs", "1"},
                                              {"--epochs", "1001"},
                                              {"--steps", "50"},
                                              {"--seconds", "2"},
                                              {"--preset", "huge"}}) {
    RunResult refused = run_phri(with({"bench", "--data", data}, bad));
    EXPECT_EQ(refused.exit_code, 2) << bad[0] << " " << bad[1];
    EXPECT_NE(refused.output.find(bad[0].substr(2)), std::string::npos) << refused.output;
  }
  RunResult no_data = run_phri({"bench", "--epochs", "4"});
  EXPECT_EQ(no_data.exit_code, 2);
  EXPECT_NE(no_data.output.find("--data"), std::string::npos) << no_data.output;
  RunResult missing = run_phri({"bench", "--data", scratch.folder("none") + "/x"});
  EXPECT_EQ(missing.exit_code, 2) << missing.output;
}

}  // namespace
}  // namespace phri
