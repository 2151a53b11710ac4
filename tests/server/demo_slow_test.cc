// What scripts/run.sh relies on, at full size (slow: the paper-sized simulated dataset, a
// 16-job sweep): `phri serve --demo` seeds an empty data folder once, and a smoke sweep of all
// 8 conditions × 2 seeds runs to the end with every download.
#include <gtest/gtest.h>

#include "server_harness.h"

namespace phri::testing {
namespace {

TEST(Demo, SeedsAnEmptyDataFolderOnce) {
  ScratchDir dir("demo");
  const fs::path data = dir.path() / "data";
  ServerProcess server(data, {"--demo", "--jobs", "1"});
  ASSERT_TRUE(server.start(300)) << server.log();
  const json datasets = server.get("/api/v1/datasets").parsed();
  ASSERT_EQ(datasets["total"], 1);
  const json d = datasets["items"][0];
  EXPECT_EQ(d["trajectories"], 136);
  EXPECT_EQ(d["splits"], (json{{"train", 88}, {"val", 24}, {"test", 24}}));
  EXPECT_EQ(
      d["simulator"],
      (json{{"seed", 1}, {"per_condition", {11, 3, 3}}, {"steps", 900}, {"stance", "random"}}));
  const json sweeps = server.get("/api/v1/sweeps").parsed();
  ASSERT_EQ(sweeps["total"], 1);
  const json s = sweeps["items"][0];
  EXPECT_EQ(s["preset"], "quick");
  EXPECT_EQ(s["conditions"].size(), 8u);
  EXPECT_EQ(s["seeds"], (json{0, 1}));
  EXPECT_EQ(s["counts"]["total"], 16);
  EXPECT_EQ(server.request("POST", "/api/v1/sweeps/1/cancel").status, 200);
  EXPECT_EQ(server.terminate(), 0);

  ASSERT_TRUE(server.start()) << server.log();  // not empty any more: nothing new
  EXPECT_EQ(server.get("/api/v1/datasets").parsed()["total"], 1);
  EXPECT_EQ(server.get("/api/v1/sweeps").parsed()["total"], 1);
}

TEST(Demo, SmokeSweepOfEveryConditionAndTwoSeeds) {
  ScratchDir dir("smoke-8x2");
  ServerProcess server(dir.path() / "data", {"--jobs", "2"});
  ASSERT_TRUE(server.start()) << server.log();
  Reply d =
      server.post("/api/v1/datasets",
                  {{"simulator", {{"seed", 1}, {"per_condition", {2, 1, 1}}, {"steps", 120}}}});
  ASSERT_EQ(d.status, 201) << d.body;
  Reply s = server.post(
      "/api/v1/sweeps",
      {{"name", "smoke"}, {"dataset_id", d.parsed()["id"]}, {"preset", "smoke"}, {"num_seeds", 2}});
  ASSERT_EQ(s.status, 201) << s.body;
  const json sweep = s.parsed();
  ASSERT_EQ(sweep["jobs"].size(), 16u);
  const std::string base = "/api/v1/sweeps/" + std::to_string(sweep["id"].get<int64_t>());
  ASSERT_TRUE(server.wait_for(
      base, [](const json& x) { return x["state"] == "succeeded"; }, 600))
      << server.get(base).body;
  const json table = server.get(base + "/table").parsed();
  ASSERT_EQ(table["rows"].size(), 8u);
  for (const json& row : table["rows"]) EXPECT_EQ(row["n"], 2);
  EXPECT_EQ(server.get(base + "/curves").parsed()["conditions"].size(), 8u);
  EXPECT_EQ(server.get(base + "/separability").parsed()["conditions"].size(), 8u);
  for (const json& id : sweep["jobs"]) {
    const std::string job = "/api/v1/jobs/" + std::to_string(id.get<int64_t>());
    EXPECT_EQ(server.get(job + "/latent").status, 200);
    EXPECT_EQ(server.get(job + "/latent.tsv").status, 200);
    EXPECT_EQ(server.get(job + "/latent-meta.tsv").status, 200);
    EXPECT_EQ(server.get(job + "/metrics.csv").status, 200);
    Reply ckpt = server.get(job + "/checkpoint");
    EXPECT_EQ(ckpt.status, 200);
    EXPECT_FALSE(ckpt.header("ETag").empty());
  }
}

}  // namespace
}  // namespace phri::testing
