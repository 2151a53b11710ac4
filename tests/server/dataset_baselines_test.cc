// A dataset's baselines from the command line (phri baselines) and the API
// (GET /datasets/{id}/baselines), over the real binary.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <future>
#include <sstream>
#include <string>

#include "server_harness.h"

namespace phri::testing {
namespace {

// phri ARGS: stdout in out, stderr in err.
CommandResult run(const std::string& args, const ScratchDir& dir) {
  return run_shell(phri_binary() + " " + args, dir.file("stderr.txt"));
}

// The baselines' shape: every key, horizon-long open-loop arrays, numbers or null.
void expect_shape(const json& b, int state_dim, bool open_loop_scored) {
  ASSERT_TRUE(b.is_object()) << b.dump();
  EXPECT_EQ(b.size(), 5u) << b.dump();
  EXPECT_EQ(b["state_dim"], state_dim);
  EXPECT_EQ(b["horizon"], 30);
  EXPECT_EQ(b["stride"], 30);
  for (const char* split : {"val", "test"}) {
    const json& s = b[split];
    ASSERT_EQ(s.size(), 3u) << s.dump();
    for (const char* key : {"persistence", "linear", "rank_k"}) {
      EXPECT_TRUE(s["obs_mse"][key].is_number()) << split << " " << key;
      EXPECT_GE(s["obs_mse"][key].get<double>(), 0.0);
    }
    for (const char* key : {"zero", "ones", "linear"}) {
      EXPECT_TRUE(s["action_mse"][key].is_number()) << split << " " << key;
    }
    for (const char* key : {"persistence", "linear"}) {
      const json& curve = s["open_loop_obs_mse"][key];
      ASSERT_EQ(curve.size(), 30u) << split << " " << key;
      EXPECT_EQ(curve[0].is_number(), open_loop_scored) << curve.dump();
    }
  }
}

TEST(BaselinesCommand, PrintsOneJsonLineAndRefusesBadInput) {
  ScratchDir dir("baselines-cli");
  const std::string data = dir.file("rope");
  ASSERT_EQ(run("simulate --quiet --out " + data + " --per-condition 1,1,1 --steps 70", dir).code,
            0);
  CommandResult r = run("baselines --data " + data, dir);
  ASSERT_EQ(r.code, 0) << r.err;
  ASSERT_EQ(r.out.find('\n'), r.out.size() - 1) << r.out;  // one line
  const json b = json::parse(r.out, nullptr, false);
  expect_shape(b, 3, true);

  r = run("baselines --data " + data + " --state-dim 5", dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const json five = json::parse(r.out, nullptr, false);
  expect_shape(five, 5, true);
  EXPECT_LE(five["val"]["obs_mse"]["rank_k"].get<double>(),
            b["val"]["obs_mse"]["rank_k"].get<double>());
  EXPECT_EQ(five["val"]["obs_mse"]["linear"], b["val"]["obs_mse"]["linear"]);

  r = run("baselines --data " + data + " --state-dim 0", dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("state-dim"), std::string::npos) << r.err;
  r = run("baselines --data " + dir.file("missing"), dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("phri: "), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_NE(run("baselines", dir).code, 0);  // --data is required
}

class BaselinesApi : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = std::make_unique<ServerProcess>(dir_.path() / "data",
                                              std::vector<std::string>{"--jobs", "1"});
    ASSERT_TRUE(server_->start()) << server_->log();
  }
  ScratchDir dir_{"baselines-api"};
  std::unique_ptr<ServerProcess> server_;
};

TEST_F(BaselinesApi, ComputedOnceKeptWithTheDatasetAndChecked) {
  Reply created = server_->post("/api/v1/datasets", tiny_dataset(90));
  ASSERT_EQ(created.status, 201) << created.body;
  const int64_t id = created.parsed()["id"].get<int64_t>();
  const std::string base = "/api/v1/datasets/" + std::to_string(id) + "/baselines";
  const fs::path kept =
      dir_.path() / "data" / "datasets" / std::to_string(id) / "baselines-k3.json";
  EXPECT_FALSE(fs::exists(kept));

  Reply first = server_->get(base);
  ASSERT_EQ(first.status, 200) << first.body;
  expect_shape(first.parsed(), 3, true);
  EXPECT_TRUE(fs::exists(kept));
  Reply second = server_->get(base + "?state_dim=3");
  ASSERT_EQ(second.status, 200) << second.body;
  EXPECT_EQ(second.parsed(), first.parsed());

  // Two first requests for one size at once: both answered, the same, one file.
  auto a = std::async(std::launch::async, [&] { return server_->get(base + "?state_dim=7"); });
  auto b = std::async(std::launch::async, [&] { return server_->get(base + "?state_dim=7"); });
  const Reply ra = a.get(), rb = b.get();
  ASSERT_EQ(ra.status, 200) << ra.body;
  ASSERT_EQ(rb.status, 200) << rb.body;
  EXPECT_EQ(ra.parsed(), rb.parsed());
  expect_shape(ra.parsed(), 7, true);
  EXPECT_EQ(json::parse(std::ifstream(kept.parent_path() / "baselines-k7.json")), ra.parsed());

  for (const char* bad : {"?state_dim=0", "?state_dim=33", "?state_dim=-1"}) {
    Reply r = server_->get(base + bad);
    EXPECT_EQ(r.status, 400) << bad;
    EXPECT_EQ(r.parsed()["error"]["code"], "out_of_range") << r.body;
    EXPECT_EQ(r.parsed()["error"]["field"], "state_dim") << r.body;
  }
  Reply word = server_->get(base + "?state_dim=three");
  EXPECT_EQ(word.status, 400);
  EXPECT_EQ(word.parsed()["error"]["field"], "state_dim") << word.body;
  Reply unknown = server_->get(base + "?k=3");
  EXPECT_EQ(unknown.status, 400);
  EXPECT_EQ(unknown.parsed()["error"]["code"], "unknown_field") << unknown.body;

  Reply missing = server_->get("/api/v1/datasets/999/baselines");
  EXPECT_EQ(missing.status, 404) << missing.body;
  EXPECT_EQ(missing.parsed()["error"]["field"], "id") << missing.body;
  EXPECT_EQ(server_->get("/api/v1/datasets/x/baselines").status, 404);

  // Kept across a restart: the file answers, not a new computation.
  ASSERT_EQ(server_->terminate(), 0);
  ASSERT_TRUE(server_->start()) << server_->log();
  Reply again = server_->get(base);
  ASSERT_EQ(again.status, 200) << again.body;
  EXPECT_EQ(again.parsed(), first.parsed());
}

}  // namespace
}  // namespace phri::testing
