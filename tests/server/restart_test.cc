// Faults with the real binary: kill -9 while jobs train, start again — running jobs go back to
// the queue and resume from their last epoch with the same final numbers as an uninterrupted
// run, and nothing finished is lost or trained again. SIGTERM stops cleanly and requeues.
#include <gtest/gtest.h>

#include "server_harness.h"

namespace phri::testing {
namespace {

json sweep_body(int64_t dataset, const json& conditions, int epochs) {
  return {{"dataset_id", dataset},
          {"preset", "smoke"},
          {"conditions", conditions},
          {"seeds", {0}},
          {"config", {{"epochs", epochs}}}};
}

std::string job_path(const json& sweep, int i) {
  return "/api/v1/jobs/" + std::to_string(sweep["jobs"][i].get<int64_t>());
}

TEST(Restart, KilledJobResumesFromItsLastEpochWithTheSameResult) {
  ScratchDir dir("restart-resume");
  const fs::path data = dir.path() / "data";
  ServerProcess server(data, {"--jobs", "2"});
  ASSERT_TRUE(server.start()) << server.log();
  Reply d = server.post("/api/v1/datasets", tiny_dataset(60));
  ASSERT_EQ(d.status, 201) << d.body;
  const int64_t dataset = d.parsed()["id"].get<int64_t>();
  const int epochs = 8;
  Reply a = server.post("/api/v1/sweeps", sweep_body(dataset, {"+D+A+C"}, epochs));
  ASSERT_EQ(a.status, 201);
  const std::string job = job_path(a.parsed(), 0);
  ASSERT_TRUE(server.wait_for(job, [](const json& j) {
    return j["state"] == "running" && j["epoch"] >= 2;
  })) << server.get(job).body;
  server.kill9();

  ASSERT_TRUE(server.start()) << server.log();
  EXPECT_NE(server.log().find("go back to the queue"), std::string::npos) << server.log();
  // The same job again, uninterrupted, for comparison.
  Reply b = server.post("/api/v1/sweeps", sweep_body(dataset, {"+D+A+C"}, epochs));
  ASSERT_EQ(b.status, 201);
  const std::string fresh = job_path(b.parsed(), 0);
  for (const std::string& path : {job, fresh}) {
    ASSERT_TRUE(server.wait_for(
        path, [](const json& j) { return is_final_state(j["state"]); }, 120));
    ASSERT_EQ(server.get(path).parsed()["state"], "succeeded") << server.get(path).body;
  }
  const json resumed = server.get(job).parsed();
  EXPECT_EQ(resumed["attempts"], 2);
  EXPECT_EQ(server.get(fresh).parsed()["attempts"], 1);
  const json m1 = server.get(job + "/metrics").parsed();
  const json m2 = server.get(fresh + "/metrics").parsed();
  ASSERT_EQ(m1["epochs"].size(), static_cast<size_t>(epochs));
  EXPECT_EQ(numbers(m1), numbers(m2));
  EXPECT_TRUE(server.get(job + "/latent?split=all").parsed()["trajectories"] ==
              server.get(fresh + "/latent?split=all").parsed()["trajectories"]);
  EXPECT_EQ(server.get(job + "/checkpoint").header("ETag"),
            server.get(fresh + "/checkpoint").header("ETag"));
}

TEST(Restart, NothingFinishedIsLostOrTrainedAgain) {
  ScratchDir dir("restart-finished");
  const fs::path data = dir.path() / "data";
  ServerProcess server(data, {"--jobs", "1"});
  ASSERT_TRUE(server.start()) << server.log();
  Reply d = server.post("/api/v1/datasets", tiny_dataset(60));
  ASSERT_EQ(d.status, 201);
  Reply s = server.post("/api/v1/sweeps",
                        sweep_body(d.parsed()["id"].get<int64_t>(), {"-D-A-C", "+D+A+C"}, 6));
  ASSERT_EQ(s.status, 201);
  const std::string first = job_path(s.parsed(), 0);
  const std::string second = job_path(s.parsed(), 1);
  ASSERT_TRUE(server.wait_for(second, [](const json& j) {
    return j["state"] == "running" && j["epoch"] >= 1;
  })) << server.get(second).body;
  const json done = server.get(first).parsed();
  ASSERT_EQ(done["state"], "succeeded");
  const std::string etag = server.get(first + "/checkpoint").header("ETag");
  const std::string metrics = server.get(first + "/metrics").body;
  server.kill9();

  ASSERT_TRUE(server.start()) << server.log();
  ASSERT_TRUE(server.wait_for(
      second, [](const json& j) { return j["state"] == "succeeded"; }, 120))
      << server.get(second).body;
  EXPECT_EQ(server.get(first).parsed(), done);  // same finish time, attempts, results
  EXPECT_EQ(server.get(first + "/checkpoint").header("ETag"), etag);
  EXPECT_EQ(server.get(first + "/metrics").body, metrics);
  EXPECT_EQ(server.get(second).parsed()["attempts"], 2);
  EXPECT_EQ(server.get(second + "/metrics").parsed()["epochs"].size(), 6u);
  const std::string sweep = "/api/v1/sweeps/" + std::to_string(s.parsed()["id"].get<int64_t>());
  EXPECT_EQ(server.get(sweep).parsed()["state"], "succeeded");
}

TEST(Restart, SigtermStopsCleanlyAndRequeuesRunningJobs) {
  ScratchDir dir("restart-sigterm");
  const fs::path data = dir.path() / "data";
  ServerProcess server(data, {"--jobs", "1"});
  ASSERT_TRUE(server.start()) << server.log();
  Reply d = server.post("/api/v1/datasets", tiny_dataset(60));
  ASSERT_EQ(d.status, 201);
  Reply s = server.post("/api/v1/sweeps",
                        sweep_body(d.parsed()["id"].get<int64_t>(), {"+D+A+C"}, 100000));
  ASSERT_EQ(s.status, 201);
  const std::string job = job_path(s.parsed(), 0);
  ASSERT_TRUE(server.wait_for(
      job, [](const json& j) { return j["state"] == "running" && j["epoch"] >= 1; }));
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(server.terminate(), 0) << server.log();
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
            5.0 * slowdown());
  EXPECT_NE(server.log().find("resumes at the next start"), std::string::npos) << server.log();
  EXPECT_NE(server.log().find("phri: stopped"), std::string::npos) << server.log();

  ASSERT_TRUE(server.start()) << server.log();
  ASSERT_TRUE(server.wait_for(job, [](const json& j) { return j["attempts"] == 2; }));
  const json again = server.get(job).parsed();
  EXPECT_GE(again["epoch"].get<int>(), 1);  // its epochs were kept
  EXPECT_FALSE(server.get(job + "/metrics").parsed()["epochs"].empty());
  EXPECT_EQ(server.request("POST", job + "/cancel").status, 200);
}

}  // namespace
}  // namespace phri::testing
