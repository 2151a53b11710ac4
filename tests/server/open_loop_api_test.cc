// Open-loop prediction over the API: the jobs' per-horizon errors (metrics, metrics.csv, the
// sweep's open-loop curves and table columns) and one trajectory predicted from a chosen start
// with a job's checkpoint (GET /jobs/{id}/open-loop), against a real server.
#include <gtest/gtest.h>

#include <string>

#include "server_harness.h"

namespace phri::testing {
namespace {

class OpenLoopApi : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = std::make_unique<ServerProcess>(dir_.path() / "data",
                                              std::vector<std::string>{"--jobs", "2"});
    ASSERT_TRUE(server_->start()) << server_->log();
    // 95 steps: starts t0 = 30 and 60 (t0 + 30 ≤ 94).
    Reply dataset = server_->post("/api/v1/datasets", tiny_dataset(95));
    ASSERT_EQ(dataset.status, 201) << dataset.body;
    const json body = {{"dataset_id", dataset.parsed()["id"]},
                       {"preset", "smoke"},
                       {"conditions", {"-D-A-C", "+D+A+C"}},
                       {"seeds", {1, 2}}};
    Reply created = server_->post("/api/v1/sweeps", body);
    ASSERT_EQ(created.status, 201) << created.body;
    sweep_ = created.parsed();
    base_ = "/api/v1/sweeps/" + std::to_string(sweep_["id"].get<int64_t>());
    ASSERT_TRUE(server_->wait_for(
        base_, [](const json& s) { return s["state"] == "succeeded"; }, 120))
        << server_->get(base_).body << server_->log();
  }
  std::string job(int i) const {
    return "/api/v1/jobs/" + std::to_string(sweep_["jobs"][i].get<int64_t>());
  }

  ScratchDir dir_{"open-loop-api"};
  std::unique_ptr<ServerProcess> server_;
  json sweep_;
  std::string base_;
};

TEST_F(OpenLoopApi, ErrorsPerHorizonInMetricsCurvesAndTable) {
  const json metrics = server_->get(job(3) + "/metrics").parsed();
  for (const char* kind : {"rollout_obs_mse", "dyn_rollout_obs_mse"}) {
    ASSERT_EQ(metrics["test"][kind].size(), 30u) << metrics.dump();
    ASSERT_EQ(metrics["epochs"][0]["val"][kind].size(), 30u);
    for (const json& v : metrics["test"][kind]) EXPECT_TRUE(v.is_number());
  }
  // k = 1 of both kinds is the same one-step prediction of the starts.
  EXPECT_EQ(metrics["test"]["rollout_obs_mse"][0], metrics["test"]["dyn_rollout_obs_mse"][0]);
  // The job record's test metrics carry them too (the store kept them).
  EXPECT_EQ(server_->get(job(3)).parsed()["test"], metrics["test"]);

  Reply csv = server_->get(job(3) + "/metrics.csv");
  ASSERT_EQ(csv.status, 200);
  const std::string header = csv.body.substr(0, csv.body.find('\n'));
  EXPECT_NE(header.find(",val_rollout_obs_mse_k10,"), std::string::npos) << header;
  EXPECT_NE(header.find(",val_dyn_rollout_obs_mse_k30"), std::string::npos) << header;

  Reply curves = server_->get(base_ + "/open-loop");
  ASSERT_EQ(curves.status, 200) << curves.body;
  const json c = curves.parsed();
  EXPECT_EQ(c["horizon"], 30);
  ASSERT_EQ(c["conditions"].size(), 2u);
  EXPECT_EQ(c["conditions"][1]["condition"], "+D+A+C");
  EXPECT_EQ(c["conditions"][1]["n"], 2);
  ASSERT_EQ(c["conditions"][1]["rollout_obs_mse"]["mean"].size(), 30u);
  ASSERT_EQ(c["conditions"][1]["dyn_rollout_obs_mse"]["std"].size(), 30u);
  const double k10 =
      (metrics["test"]["rollout_obs_mse"][9].get<double>() +
       server_->get(job(2) + "/metrics").parsed()["test"]["rollout_obs_mse"][9].get<double>()) /
      2;
  EXPECT_NEAR(c["conditions"][1]["rollout_obs_mse"]["mean"][9].get<double>(), k10, 1e-12);

  const json learning = server_->get(base_ + "/curves").parsed();
  EXPECT_TRUE(learning["conditions"][0]["rollout_obs_mse_k10"]["mean"][0].is_number());

  const json table = server_->get(base_ + "/table").parsed();
  for (const char* metric : {"rollout_obs_mse_k1", "rollout_obs_mse_k10", "rollout_obs_mse_k30",
                             "dyn_rollout_obs_mse_k10"}) {
    EXPECT_TRUE(table["rows"][0][metric]["mean"].is_number()) << metric << table.dump();
    EXPECT_TRUE(table["rows"][0][metric]["p"].is_number()) << metric;
  }
}

TEST_F(OpenLoopApi, OneTrajectoryPredictedFromAStart) {
  const json j = server_->get(job(3)).parsed();
  const json trajectories =
      server_
          ->get("/api/v1/datasets/" + std::to_string(j["dataset_id"].get<int64_t>()) +
                "/trajectories?limit=500")
          .parsed()["items"];
  int test_index = -1;
  for (const json& t : trajectories) {
    if (t["split"] == "test") {
      test_index = t["index"].get<int>();
      break;
    }
  }
  ASSERT_GE(test_index, 0);
  const std::string path = job(3) + "/open-loop?trajectory=" + std::to_string(test_index);
  Reply r = server_->get(path + "&start=30&kind=memory");
  ASSERT_EQ(r.status, 200) << r.body;
  const json p = r.parsed();
  EXPECT_EQ(p["start"], 30);
  EXPECT_EQ(p["horizon"], 30);
  ASSERT_EQ(p["observed"].size(), 31u);
  ASSERT_EQ(p["predicted"].size(), 30u);
  EXPECT_EQ(p["observed"][0].size(), 60u);
  EXPECT_EQ(p["predicted"][0].size(), 60u);
  ASSERT_EQ(p["mse"].size(), 30u);
  // The same start's dynamics-driven prediction agrees at k = 1 only.
  const json d = server_->get(path + "&start=30&kind=dynamics").parsed();
  EXPECT_EQ(d["predicted"][0], p["predicted"][0]);
  EXPECT_NE(d["predicted"][10], p["predicted"][10]);

  // Refusals name the parameter.
  for (const auto& [query, field] :
       std::vector<std::pair<std::string, std::string>>{{"&start=65", "start"},
                                                        {"&kind=sideways", "kind"},
                                                        {"&horizon=0", "horizon"},
                                                        {"&colour=red", "colour"}}) {
    Reply bad = server_->get(path + query);
    EXPECT_EQ(bad.status, 400) << query << " " << bad.body;
    EXPECT_EQ(bad.parsed()["error"]["field"], field) << bad.body;
  }
  Reply no_trajectory = server_->get(job(3) + "/open-loop");
  EXPECT_EQ(no_trajectory.status, 400);
  EXPECT_EQ(no_trajectory.parsed()["error"]["field"], "trajectory");
  Reply far = server_->get(job(3) + "/open-loop?trajectory=9999");
  EXPECT_EQ(far.status, 404);
  EXPECT_EQ(far.parsed()["error"]["field"], "trajectory");
}

}  // namespace
}  // namespace phri::testing
