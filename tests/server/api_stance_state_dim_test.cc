// The simulator's stance and the state dimension through the API: a dataset records the stance
// it was simulated with, and a sweep with config.state_dim = 6 trains jobs whose latents and
// checkpoints are 6-D.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "api/json_shapes.h"
#include "phri/checkpoint.h"
#include "phri/train_config.h"
#include "server_harness.h"

namespace phri::testing {
namespace {

class StanceStateDimTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = std::make_unique<ServerProcess>(dir_.path() / "data",
                                              std::vector<std::string>{"--jobs", "1"});
    ASSERT_TRUE(server_->start()) << server_->log();
  }
  json dataset(const json& simulator) {
    Reply r = server_->post("/api/v1/datasets", {{"name", "tiny"}, {"simulator", simulator}});
    EXPECT_EQ(r.status, 201) << r.body;
    return r.parsed();
  }
  ScratchDir dir_{"api-stance-state-dim"};
  std::unique_ptr<ServerProcess> server_;
};

TEST_F(StanceStateDimTest, DatasetsRecordTheirStance) {
  const json small = {{"seed", 2}, {"per_condition", {1, 0, 0}}, {"steps", 20}};
  const json plain = dataset(small);
  EXPECT_EQ(plain["simulator"]["stance"], "random");
  json centered_request = small;
  centered_request["stance"] = "centered";
  const json centered = dataset(centered_request);
  EXPECT_EQ(centered["simulator"]["stance"], "centered");
  const std::string path = "/api/v1/datasets/" + std::to_string(centered["id"].get<int64_t>());
  EXPECT_EQ(server_->get(path).parsed()["simulator"]["stance"], "centered");

  // Another stance, another body: the same seed gives other observations.
  json arm_request = small;
  arm_request["stance"] = "arm";
  const json arm = dataset(arm_request);
  const auto first_row = [&](const json& d) {
    const std::string p = "/api/v1/datasets/" + std::to_string(d["id"].get<int64_t>());
    return server_->get(p + "/trajectories/0").parsed()["obs"][0];
  };
  EXPECT_NE(first_row(plain), first_row(arm));
  EXPECT_NE(first_row(arm), first_row(centered));
}

TEST_F(StanceStateDimTest, OpenApiDescribesTheStanceAndEveryConfigKey) {
  const json schemas = server_->get("/api/v1/openapi.json").parsed()["components"]["schemas"];
  const json stance = schemas["DatasetCreate"]["properties"]["simulator"]["properties"]["stance"];
  EXPECT_EQ(stance["enum"], (json{"random", "arm", "centered"}));
  EXPECT_EQ(stance["default"], "random");
  std::vector<std::string> described, keys;
  for (const auto& [key, _] : schemas["Config"]["properties"].items()) described.push_back(key);
  const json config = to_json(TrainConfig{});
  for (const auto& [key, _] : config.items()) keys.push_back(key);
  EXPECT_EQ(described, keys);  // both sorted by name
  EXPECT_EQ(schemas["Config"]["properties"]["state_dim"]["maximum"], 32);
}

TEST(DatasetJson, ASimulatedDatasetWithoutAStanceWasSimulatedWithTheArmStance) {
  server::DatasetRecord old;
  old.source = "simulator";
  old.params = {{"seed", 1}, {"per_condition", {11, 3, 3}}, {"steps", 900}};
  EXPECT_EQ(server::to_json(old)["simulator"]["stance"], "arm");
  server::DatasetRecord imported;
  imported.source = "import";
  EXPECT_TRUE(server::to_json(imported)["simulator"].is_null());
  SimulationOptions options;
  options.stance = RopeStance::kCentered;
  EXPECT_EQ(
      server::to_json(options),
      (json{{"seed", 1}, {"per_condition", {11, 3, 3}}, {"steps", 900}, {"stance", "centered"}}));
}

TEST_F(StanceStateDimTest, SweepWithASixDimensionalState) {
  const json d = dataset({{"seed", 1}, {"per_condition", {1, 1, 1}}, {"steps", 40}});
  Reply created = server_->post("/api/v1/sweeps", {{"name", "six"},
                                                   {"dataset_id", d["id"]},
                                                   {"preset", "smoke"},
                                                   {"conditions", {"+D+A+C"}},
                                                   {"seeds", {1}},
                                                   {"config", {{"state_dim", 6}}}});
  ASSERT_EQ(created.status, 201) << created.body;
  const json sweep = created.parsed();
  EXPECT_EQ(sweep["config"]["state_dim"], 6);
  const std::string base = "/api/v1/sweeps/" + std::to_string(sweep["id"].get<int64_t>());
  ASSERT_TRUE(server_->wait_for(
      base, [](const json& s) { return s["state"] == "succeeded"; }, 120 * slowdown()))
      << server_->get(base).body << server_->log();

  const std::string job = "/api/v1/jobs/" + std::to_string(sweep["jobs"][0].get<int64_t>());
  EXPECT_TRUE(server_->get(job).parsed()["test"]["obs_mse"].is_number());
  const json latent = server_->get(job + "/latent").parsed();
  EXPECT_EQ(latent["state_dim"], 6);
  ASSERT_FALSE(latent["trajectories"].empty());
  EXPECT_EQ(latent["trajectories"][0]["states"][0].size(), 6u);

  Reply ckpt = server_->get(job + "/checkpoint");
  ASSERT_EQ(ckpt.status, 200) << ckpt.body;
  Result<SafetensorsFile> file = decode_safetensors(ckpt.body);
  ASSERT_TRUE(file.ok()) << file.status().message();
  const SafeTensor* enc = file->find("enc_s.6.weight");
  const SafeTensor* dec = file->find("dec.0.weight");
  ASSERT_TRUE(enc != nullptr && dec != nullptr);
  EXPECT_EQ(enc->shape, (std::vector<int64_t>{12, 16}));  // μ and σ of s; smoke: hidden 16
  EXPECT_EQ(dec->shape, (std::vector<int64_t>{16, 6}));
  EXPECT_EQ(json::parse(file->metadata.at("config"))["state_dim"], 6);
}

}  // namespace
}  // namespace phri::testing
