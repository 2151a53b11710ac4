// The job lifecycle over the API: a running job stops within a second of its cancel, a
// cancelled or failed job can be retried from scratch, a sweep's cancel reaches every unfinished
// job, and a failed job says why.
#include <gtest/gtest.h>

#include "server_harness.h"

namespace phri::testing {
namespace {

class JobsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = std::make_unique<ServerProcess>(dir_.path() / "data",
                                              std::vector<std::string>{"--jobs", "1"});
    ASSERT_TRUE(server_->start()) << server_->log();
    Reply d = server_->post("/api/v1/datasets", tiny_dataset(60));
    ASSERT_EQ(d.status, 201) << d.body;
    dataset_ = d.parsed()["id"].get<int64_t>();
  }
  // A sweep of smoke jobs that train for a long time (many epochs).
  json long_sweep(int conditions, int epochs = 100000) {
    json c = json::array();
    const char* all[] = {"+D+A+C", "-D-A-C", "+D-A+C", "-D+A-C"};
    for (int i = 0; i < conditions; ++i) c.push_back(all[i]);
    Reply r = server_->post("/api/v1/sweeps", {{"dataset_id", dataset_},
                                               {"preset", "smoke"},
                                               {"conditions", c},
                                               {"num_seeds", 1},
                                               {"config", {{"epochs", epochs}}}});
    EXPECT_EQ(r.status, 201) << r.body;
    return r.parsed();
  }
  static std::string job_path(const json& sweep, int i) {
    return "/api/v1/jobs/" + std::to_string(sweep["jobs"][i].get<int64_t>());
  }

  ScratchDir dir_{"jobs"};
  std::unique_ptr<ServerProcess> server_;
  int64_t dataset_ = 0;
};

TEST_F(JobsTest, RunningJobStopsWithinASecondAndCanBeRetried) {
  const json sweep = long_sweep(1);
  const std::string job = job_path(sweep, 0);
  ASSERT_TRUE(server_->wait_for(job, [](const json& j) {
    return j["state"] == "running" && j["progress"] > 0;
  })) << server_->get(job).body;

  const auto start = std::chrono::steady_clock::now();
  Reply cancel = server_->request("POST", job + "/cancel");
  ASSERT_EQ(cancel.status, 200) << cancel.body;
  ASSERT_TRUE(server_->wait_for(
      job, [](const json& j) { return j["state"] == "cancelled"; }, 5));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(seconds, 1.0 * slowdown());
  EXPECT_EQ(server_->get(job).parsed()["finished_at"].is_null(), false);

  Reply retry = server_->request("POST", job + "/retry");
  ASSERT_EQ(retry.status, 200) << retry.body;
  EXPECT_TRUE(retry.parsed()["state"] == "queued" || retry.parsed()["state"] == "running");
  EXPECT_EQ(retry.parsed()["epoch"], 0);
  EXPECT_TRUE(retry.parsed()["error"].is_null());
  ASSERT_TRUE(server_->wait_for(job, [](const json& j) { return j["state"] == "running"; }));
  EXPECT_EQ(server_->get(job).parsed()["attempts"], 2);
  EXPECT_EQ(server_->request("POST", job + "/retry").status, 409);  // running: not retriable
  ASSERT_EQ(server_->request("POST", job + "/cancel").status, 200);
  ASSERT_TRUE(server_->wait_for(
      job, [](const json& j) { return j["state"] == "cancelled"; }, 5));
  EXPECT_EQ(server_->request("POST", job + "/cancel").status, 409);
}

TEST_F(JobsTest, QueuedJobIsCancelledAtOnce) {
  const json sweep = long_sweep(2);
  const std::string second = job_path(sweep, 1);
  ASSERT_TRUE(
      server_->wait_for(job_path(sweep, 0), [](const json& j) { return j["state"] == "running"; }));
  EXPECT_EQ(server_->get(second).parsed()["state"], "queued");  // one slot
  Reply cancel = server_->request("POST", second + "/cancel");
  ASSERT_EQ(cancel.status, 200);
  EXPECT_EQ(cancel.parsed()["state"], "cancelled");
  EXPECT_EQ(server_->get(second).parsed()["attempts"], 0);
}

TEST_F(JobsTest, SweepCancelStopsEveryUnfinishedJob) {
  const json sweep = long_sweep(3);
  const std::string base = "/api/v1/sweeps/" + std::to_string(sweep["id"].get<int64_t>());
  ASSERT_TRUE(server_->wait_for(base, [](const json& s) { return s["counts"]["running"] == 1; }));
  Reply cancel = server_->request("POST", base + "/cancel");
  ASSERT_EQ(cancel.status, 200) << cancel.body;
  EXPECT_EQ(cancel.parsed()["cancelled_jobs"], 3);
  ASSERT_TRUE(server_->wait_for(
      base, [](const json& s) { return s["state"] == "cancelled"; }, 5))
      << server_->get(base).body;
  const json s = server_->get(base).parsed();
  EXPECT_EQ(s["counts"]["cancelled"], 3);
  EXPECT_EQ(s["eta_seconds"], 0);
  EXPECT_EQ(server_->get("/api/v1/jobs?state=cancelled").parsed()["total"], 3);
  // Cancelling again changes nothing.
  Reply again = server_->request("POST", base + "/cancel");
  EXPECT_EQ(again.status, 200);
  EXPECT_EQ(again.parsed()["cancelled_jobs"], 0);
}

TEST_F(JobsTest, FailedJobSaysWhyAndRetries) {
  // A dataset whose folder goes from the data folder while its job waits: the job fails,
  // saying so (a sweep submitted once the folder is gone is refused, naming dataset_id).
  const std::string blocker = job_path(long_sweep(1), 0);
  ASSERT_TRUE(server_->wait_for(blocker, [](const json& j) { return j["state"] == "running"; }));
  Reply d = server_->post("/api/v1/datasets", tiny_dataset(20, 7));
  ASSERT_EQ(d.status, 201);
  const int64_t id = d.parsed()["id"].get<int64_t>();
  const json body = {{"dataset_id", id}, {"preset", "smoke"}, {"conditions", {"+D+A+C"}}};
  Reply s = server_->post("/api/v1/sweeps", body);
  ASSERT_EQ(s.status, 201);
  fs::remove_all(dir_.path() / "data" / "datasets" / std::to_string(id));
  ASSERT_EQ(server_->request("POST", blocker + "/cancel").status, 200);
  const std::string job = job_path(s.parsed(), 0);
  ASSERT_TRUE(server_->wait_for(job, [](const json& j) { return j["state"] == "failed"; }));
  const json failed = server_->get(job).parsed();
  ASSERT_TRUE(failed["error"].is_string());
  EXPECT_NE(failed["error"].get<std::string>().find("dataset"), std::string::npos);
  EXPECT_EQ(server_->get(job + "/checkpoint").status, 409);
  EXPECT_EQ(server_->get(job + "/latent").status, 409);
  EXPECT_EQ(server_->get(job + "/metrics").parsed()["test"], nullptr);
  const std::string sweep = "/api/v1/sweeps/" + std::to_string(s.parsed()["id"].get<int64_t>());
  EXPECT_EQ(server_->get(sweep).parsed()["state"], "failed");

  Reply retry = server_->request("POST", job + "/retry");
  ASSERT_EQ(retry.status, 200) << retry.body;
  ASSERT_TRUE(server_->wait_for(job, [](const json& j) { return j["state"] == "failed"; }));
  EXPECT_EQ(server_->get(job).parsed()["attempts"], 2);  // started twice, the second from scratch
  Reply refused = server_->post("/api/v1/sweeps", body);
  EXPECT_EQ(refused.status, 409) << refused.body;
  EXPECT_EQ(refused.parsed()["error"]["field"], "dataset_id") << refused.body;
}

}  // namespace
}  // namespace phri::testing
