// Grid sweeps against a real server: POST /sweeps with "grid" (its validation, jobs as
// conditions × grid points × seeds with the point in their config), and the table, curves,
// separability, open-loop, CSVs and compare grouped by (condition, grid point), with p and shift
// against the reference at the same point.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "phri/sweep_table.h"
#include "server_harness.h"

namespace phri::testing {
namespace {

std::string first_line(const std::string& text) {
  return text.substr(0, text.find('\n'));
}

class GridApi : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = std::make_unique<ServerProcess>(dir_.path() / "data",
                                              std::vector<std::string>{"--jobs", "2"});
    ASSERT_TRUE(server_->start()) << server_->log();
    Reply d = server_->post("/api/v1/datasets", tiny_dataset(61));
    ASSERT_EQ(d.status, 201) << d.body;
    dataset_ = d.parsed()["id"];
  }
  json body(json grid, json extra = json::object()) const {
    json b = {{"dataset_id", dataset_},
              {"preset", "smoke"},
              {"conditions", {"-D-A-C", "+D+A+C"}},
              {"seeds", {0, 1}},
              {"grid", std::move(grid)}};
    if (extra.is_object()) b.update(extra);
    return b;
  }
  ScratchDir dir_{"grid-api"};
  std::unique_ptr<ServerProcess> server_;
  json dataset_;
};

TEST_F(GridApi, RefusesGridsThatAreNotConfigValues) {
  struct Case {
    json grid;
    json extra;
    std::string code, field;
  };
  const std::vector<Case> cases = {
      {json::array({1}), {}, "wrong_type", "grid"},
      {{{"not_a_key", {1}}}, {}, "unknown_field", "grid.not_a_key"},
      {{{"n_rc", 20}}, {}, "wrong_type", "grid.n_rc"},
      {{{"n_rc", json::array()}}, {}, "wrong_type", "grid.n_rc"},
      {{{"n_rc", {20, -5}}}, {}, "invalid_argument", "grid.n_rc[1]"},
      {{{"n_rc", {20, 2.5}}}, {}, "invalid_argument", "grid.n_rc[1]"},
      {{{"lr", {0.001, "fast"}}}, {}, "invalid_argument", "grid.lr[1]"},
      {{{"n_rc", {20, 40, 20.0}}}, {}, "invalid_argument", "grid.n_rc[2]"},
      {{{"n_rc", {20, 40}}}, {{"config", {{"n_rc", 30}}}}, "invalid_argument", "grid.n_rc"},
      // 2 conditions × 501 points × 1 seed.
      {{{"epochs",
         [] {
           json v = json::array();
           for (int i = 1; i <= 501; ++i) v.push_back(i);
           return v;
         }()}},
       {{"seeds", {0}}},
       "out_of_range",
       "grid"},
      // 10⁸ points: refused without listing them.
      {{{"epochs", {1, 2, 3, 4, 5, 6, 7, 8, 9, 10}},
        {"batch", {1, 2, 3, 4, 5, 6, 7, 8, 9, 10}},
        {"hidden", {1, 2, 3, 4, 5, 6, 7, 8, 9, 10}},
        {"history_dim", {1, 2, 3, 4, 5, 6, 7, 8, 9, 10}},
        {"n_rc", {1, 2, 3, 4, 5, 6, 7, 8, 9, 10}},
        {"state_dim", {1, 2, 3, 4, 5, 6, 7, 8, 9, 10}},
        {"beta1", {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0}},
        {"beta2", {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0}}},
       {},
       "out_of_range",
       "grid"},
  };
  for (const Case& c : cases) {
    Reply r = server_->post("/api/v1/sweeps", body(c.grid, c.extra));
    EXPECT_EQ(r.status, 400) << c.grid.dump() << " " << r.body;
    EXPECT_EQ(r.parsed()["error"]["field"], c.field) << c.grid.dump() << " " << r.body;
    EXPECT_EQ(r.parsed()["error"]["code"], c.code) << c.grid.dump() << " " << r.body;
  }
  // What the validation checks of a value is what config checks: the same message.
  Reply in_config =
      server_->post("/api/v1/sweeps", body(json(nullptr), {{"config", {{"n_rc", -5}}}}));
  Reply in_grid = server_->post("/api/v1/sweeps", body({{"n_rc", {-5}}}));
  EXPECT_EQ(in_config.parsed()["error"]["message"], in_grid.parsed()["error"]["message"]);
  EXPECT_EQ(in_config.parsed()["error"]["field"], "config.n_rc");
  // No refused request made a sweep or a job.
  EXPECT_EQ(server_->get("/api/v1/sweeps").parsed()["total"], 0);
  EXPECT_EQ(server_->get("/api/v1/jobs").parsed()["total"], 0);
}

TEST_F(GridApi, JobsPerPointAndResultsGroupedByConditionAndPoint) {
  Reply created = server_->post("/api/v1/sweeps", body({{"n_rc", {20, 40.0}}}));
  ASSERT_EQ(created.status, 201) << created.body;
  const json sweep = created.parsed();
  EXPECT_EQ(sweep["grid"], (json{{"n_rc", {20, 40}}}));  // 40.0 kept as the integer it is
  ASSERT_EQ(sweep["jobs"].size(), 8u);
  const std::string base = "/api/v1/sweeps/" + std::to_string(sweep["id"].get<int64_t>());
  ASSERT_TRUE(server_->wait_for(
      base, [](const json& j) { return j["state"] == "succeeded"; }, 180))
      << server_->get(base).body;

  // Conditions outer, then grid points, then seeds; each job's config holds its point.
  const json jobs =
      server_->get("/api/v1/jobs?sweep_id=" + std::to_string(sweep["id"].get<int64_t>()))
          .parsed()["items"];
  ASSERT_EQ(jobs.size(), 8u);
  std::map<std::pair<std::string, int>, std::vector<double>> obs;  // test obs MSE per row
  for (size_t i = 0; i < jobs.size(); ++i) {
    const json& j = jobs[i];
    const int n_rc = i % 4 < 2 ? 20 : 40;
    EXPECT_EQ(j["condition"], i < 4 ? "-D-A-C" : "+D+A+C") << i;
    EXPECT_EQ(j["grid"], (json{{"n_rc", n_rc}})) << i;
    EXPECT_EQ(j["seed"], i % 2) << i;
    EXPECT_EQ(j["config"]["n_rc"], n_rc) << i;
    obs[{j["condition"], n_rc}].push_back(j["test"]["obs_mse"].get<double>());
  }
  EXPECT_EQ(server_->get(base).parsed()["config"]["n_rc"], 50);  // the sweep's own, the preset's
  // The point is what trained: a reservoir of 40 has a larger checkpoint than one of 20.
  const std::string first = "/api/v1/jobs/" + std::to_string(jobs[0]["id"].get<int64_t>());
  const std::string third = "/api/v1/jobs/" + std::to_string(jobs[2]["id"].get<int64_t>());
  EXPECT_LT(server_->get(first + "/checkpoint").body.size(),
            server_->get(third + "/checkpoint").body.size());

  // Table: a row per (condition, point); shift and p against +D+A+C at the same point.
  const json table = server_->get(base + "/table").parsed();
  EXPECT_EQ(table["grid"], sweep["grid"]);
  ASSERT_EQ(table["rows"].size(), 4u) << table.dump();
  const std::vector<std::pair<std::string, int>> order = {
      {"-D-A-C", 20}, {"-D-A-C", 40}, {"+D+A+C", 20}, {"+D+A+C", 40}};
  for (size_t i = 0; i < order.size(); ++i) {
    const json& row = table["rows"][i];
    const auto& [condition, n_rc] = order[i];
    EXPECT_EQ(row["condition"], condition);
    EXPECT_EQ(row["grid"], (json{{"n_rc", n_rc}}));
    EXPECT_EQ(row["n"], 2);
    const std::vector<double>& mine = obs[{condition, n_rc}];
    EXPECT_DOUBLE_EQ(row["obs_mse"]["mean"].get<double>(), (mine[0] + mine[1]) / 2);
    if (condition == "+D+A+C") {
      EXPECT_TRUE(row["obs_mse"]["hl"].is_null());
      continue;
    }
    const auto same = hodges_lehmann(mine, obs[{"+D+A+C", n_rc}]);
    const auto other = hodges_lehmann(mine, obs[{"+D+A+C", n_rc == 20 ? 40 : 20}]);
    ASSERT_TRUE(same && other);
    EXPECT_DOUBLE_EQ(row["obs_mse"]["hl"]["shift"].get<double>(), same->shift);
    EXPECT_NE(same->shift, other->shift);  // so the line above tells the two apart
    EXPECT_DOUBLE_EQ(row["p_obs"].get<double>(), mann_whitney_u(mine, obs[{"+D+A+C", n_rc}])->p);
  }
  EXPECT_TRUE(table["best_grid"]["obs_mse"].is_object());

  // Curves, separability and open loop: the same rows, each naming its point.
  for (const char* route : {"/curves", "/separability", "/open-loop"}) {
    const json rows = server_->get(base + route).parsed()["conditions"];
    ASSERT_EQ(rows.size(), 4u) << route;
    for (size_t i = 0; i < order.size(); ++i) {
      EXPECT_EQ(rows[i]["condition"], order[i].first) << route;
      EXPECT_EQ(rows[i]["grid"], (json{{"n_rc", order[i].second}})) << route;
    }
  }
  const json curves = server_->get(base + "/curves").parsed()["conditions"];
  EXPECT_EQ(curves[1]["n"], (json{2}));
  EXPECT_EQ(server_->get(base + "/open-loop").parsed()["conditions"][3]["n"], 2);
  EXPECT_EQ(server_->get(base + "/separability").parsed()["conditions"][0]["n"], 2);

  // CSVs: a column per grid key.
  Reply table_csv = server_->get(base + "/table.csv");
  EXPECT_EQ(first_line(table_csv.body).rfind("condition,n_rc,n,action_mse_mean,", 0), 0u)
      << table_csv.body;
  EXPECT_NE(table_csv.body.find("\n-D-A-C,40,2,"), std::string::npos) << table_csv.body;
  Reply jobs_csv = server_->get(base + "/jobs.csv");
  EXPECT_EQ(first_line(jobs_csv.body).rfind("job_id,condition,seed,n_rc,state,", 0), 0u);
  EXPECT_NE(jobs_csv.body.find(",-D-A-C,1,40,succeeded,"), std::string::npos) << jobs_csv.body;
  Reply metrics_csv = server_->get(base + "/metrics.csv");
  EXPECT_EQ(first_line(metrics_csv.body), "job_id,condition,seed,n_rc,epoch,split,metric,value");
  EXPECT_NE(metrics_csv.body.find(",+D+A+C,0,40,1,test,obs_mse,"), std::string::npos);

  // Compare: the grid sweep's rows with their points beside a sweep without a grid.
  Reply plain = server_->post("/api/v1/sweeps", body(json(nullptr), {{"conditions", {"+D+A+C"}}}));
  ASSERT_EQ(plain.status, 201) << plain.body;
  EXPECT_EQ(plain.parsed()["grid"], json::object());
  const std::string plain_id = std::to_string(plain.parsed()["id"].get<int64_t>());
  ASSERT_TRUE(server_->wait_for(
      "/api/v1/sweeps/" + plain_id, [](const json& j) { return j["state"] == "succeeded"; }, 120));
  const json compared =
      server_
          ->get("/api/v1/compare?sweeps=" + std::to_string(sweep["id"].get<int64_t>()) + "," +
                plain_id)
          .parsed()["sweeps"];
  ASSERT_EQ(compared.size(), 2u);
  EXPECT_EQ(compared[0]["grid"], sweep["grid"]);
  EXPECT_EQ(compared[0]["table"]["rows"].size(), 4u);
  EXPECT_EQ(compared[1]["table"]["rows"][0]["grid"], json::object());
  EXPECT_EQ(first_line(server_->get("/api/v1/sweeps/" + plain_id + "/table.csv").body)
                .rfind("condition,n,", 0),
            0u);
}

// A grid over state_dim: the table's rank_k baseline is given at every k of the grid, each row
// with its state_dim and the dataset's own baselines at that k.
TEST_F(GridApi, StateDimGridHasARankKBaselinePerValue) {
  Reply created = server_->post("/api/v1/sweeps", body({{"state_dim", {2, 4}}}, {{"seeds", {0}}}));
  ASSERT_EQ(created.status, 201) << created.body;
  const std::string id = std::to_string(created.parsed()["id"].get<int64_t>());
  const json base = server_->get("/api/v1/sweeps/" + id).parsed();
  const int sweep_k = base["config"].value("state_dim", 3);
  Reply table = server_->get("/api/v1/sweeps/" + id + "/table");
  ASSERT_EQ(table.status, 200) << table.body;
  const json b = table.parsed()["baselines"];
  ASSERT_TRUE(b.is_object()) << table.body;
  EXPECT_EQ(b["state_dim"], sweep_k);
  std::map<int, double> rank_k;
  for (const json& r : b["rows"]) {
    if (r["name"] == "rank_k") rank_k[r["state_dim"].get<int>()] = r["obs_mse"].get<double>();
  }
  std::set<int> want = {sweep_k, 2, 4};
  ASSERT_EQ(rank_k.size(), want.size()) << b.dump();
  for (int k : want) {
    ASSERT_TRUE(rank_k.count(k)) << k << " " << b.dump();
    const json direct = server_
                            ->get("/api/v1/datasets/" + std::to_string(dataset_.get<int64_t>()) +
                                  "/baselines?state_dim=" + std::to_string(k))
                            .parsed();
    EXPECT_EQ(rank_k[k], direct["test"]["obs_mse"]["rank_k"].get<double>()) << k;
  }
  EXPECT_GT(rank_k[2], rank_k[4]);  // a wider code reconstructs better
}

TEST_F(GridApi, OpenApiDescribesGridsJobAnnotationsAndDatasetDelete) {
  const json doc = server_->get("/api/v1/openapi.json").parsed();
  const json& schemas = doc["components"]["schemas"];
  EXPECT_TRUE(schemas["SweepCreate"]["properties"].contains("grid"));
  EXPECT_TRUE(schemas["Sweep"]["properties"].contains("grid"));
  for (const char* field : {"grid", "name", "notes", "tags"}) {
    EXPECT_TRUE(schemas["Job"]["properties"].contains(field)) << field;
  }
  EXPECT_TRUE(schemas["Table"]["properties"]["rows"]["items"]["properties"].contains("grid"));
  const json& paths = doc["paths"];
  EXPECT_TRUE(paths["/api/v1/jobs/{id}"]["patch"].contains("requestBody"));
  EXPECT_TRUE(paths["/api/v1/datasets/{id}"]["delete"]["responses"].contains("409"));
  std::vector<std::string> params;
  for (const json& p : paths["/api/v1/jobs"]["get"]["parameters"]) params.push_back(p["name"]);
  EXPECT_NE(std::find(params.begin(), params.end(), "tag"), params.end());
  EXPECT_NE(std::find(params.begin(), params.end(), "order"), params.end());
}

}  // namespace
}  // namespace phri::testing
