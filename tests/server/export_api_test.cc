// A sweep's results as CSV (table.csv, jobs.csv, metrics.csv) and several sweeps' tables side
// by side (GET /compare), against a real server.
#include <gtest/gtest.h>

#include <sstream>
#include <string>
#include <vector>

#include "server_harness.h"

namespace phri::testing {
namespace {

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

std::vector<std::string> cells(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream in(line);
  for (std::string c; std::getline(in, c, ',');) out.push_back(c);
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}

class ExportApi : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = std::make_unique<ServerProcess>(dir_.path() / "data",
                                              std::vector<std::string>{"--jobs", "2"});
    ASSERT_TRUE(server_->start()) << server_->log();
    Reply d = server_->post("/api/v1/datasets", tiny_dataset(61));
    ASSERT_EQ(d.status, 201) << d.body;
    for (int i = 0; i < 2; ++i) {
      Reply s = server_->post("/api/v1/sweeps", {{"dataset_id", d.parsed()["id"]},
                                                 {"preset", "smoke"},
                                                 {"conditions", {"-D-A-C", "+D+A+C"}},
                                                 {"seeds", {0, 1}},
                                                 {"config", {{"epochs", 1 + i}}}});
      ASSERT_EQ(s.status, 201) << s.body;
      ids_.push_back(std::to_string(s.parsed()["id"].get<int64_t>()));
      ASSERT_TRUE(server_->wait_for(
          "/api/v1/sweeps/" + ids_.back(), [](const json& j) { return j["state"] == "succeeded"; },
          120));
    }
  }
  ScratchDir dir_{"export-api"};
  std::unique_ptr<ServerProcess> server_;
  std::vector<std::string> ids_;
};

TEST_F(ExportApi, TableJobsAndMetricsAsCsv) {
  const std::string base = "/api/v1/sweeps/" + ids_[0];
  const json table = server_->get(base + "/table").parsed();
  Reply t = server_->get(base + "/table.csv");
  ASSERT_EQ(t.status, 200) << t.body;
  EXPECT_EQ(t.header("Content-Type").rfind("text/csv", 0), 0u);
  const auto rows = lines(t.body);
  ASSERT_EQ(rows.size(), 3u);  // header + 2 conditions
  const auto head = cells(rows[0]);
  EXPECT_EQ(head[0], "condition");
  EXPECT_EQ(head[2], "action_mse_mean");
  EXPECT_EQ(head.size(), 2 + 7 * table["metrics"].size());
  const auto first = cells(rows[1]);
  ASSERT_EQ(first.size(), head.size()) << rows[1];
  EXPECT_EQ(first[0], "-D-A-C");
  // Shortest round-trip numbers: the cell reads back as the JSON's double exactly.
  EXPECT_EQ(std::stod(first[2]), table["rows"][0]["action_mse"]["mean"].get<double>());
  const auto reference = cells(rows[2]);
  EXPECT_EQ(reference[0], "+D+A+C");
  EXPECT_EQ(reference[5], "");  // no p for the reference

  Reply j = server_->get(base + "/jobs.csv");
  ASSERT_EQ(j.status, 200);
  const auto jl = lines(j.body);
  ASSERT_EQ(jl.size(), 5u);
  EXPECT_EQ(jl[0].rfind("job_id,condition,seed,state,test_action_mse,test_obs_mse,", 0), 0u)
      << jl[0];
  EXPECT_NE(jl[1].find(",succeeded,"), std::string::npos);

  Reply m = server_->get(base + "/metrics.csv");
  ASSERT_EQ(m.status, 200);
  const auto ml = lines(m.body);
  EXPECT_EQ(ml[0], "job_id,condition,seed,epoch,split,metric,value");
  int loss = 0, test = 0;
  for (const std::string& l : ml) {
    loss += l.find(",train,loss,") != std::string::npos;
    test += l.find(",test,obs_mse,") != std::string::npos;
  }
  EXPECT_EQ(loss, 4);  // 4 jobs × 1 epoch
  EXPECT_EQ(test, 4);
  EXPECT_EQ(server_->get("/api/v1/sweeps/99/table.csv").status, 404);
}

TEST_F(ExportApi, CompareGivesTheTablesSideBySide) {
  Reply c = server_->get("/api/v1/compare?sweeps=" + ids_[0] + "," + ids_[1]);
  ASSERT_EQ(c.status, 200) << c.body;
  const json s = c.parsed()["sweeps"];
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(std::to_string(s[1]["id"].get<int64_t>()), ids_[1]);
  EXPECT_EQ(s[1]["config"]["epochs"], 2);
  EXPECT_EQ(s[0]["table"], server_->get("/api/v1/sweeps/" + ids_[0] + "/table").parsed());
  for (const auto& [query, code] :
       std::vector<std::pair<std::string, int>>{{"", 400},
                                                {"?sweeps=" + ids_[0], 400},
                                                {"?sweeps=" + ids_[0] + "," + ids_[0], 400},
                                                {"?sweeps=" + ids_[0] + ",999", 404},
                                                {"?sweeps=" + ids_[0] + ",x", 404}}) {
    Reply r = server_->get("/api/v1/compare" + query);
    EXPECT_EQ(r.status, code) << query << " " << r.body;
    EXPECT_EQ(r.parsed()["error"]["field"], "sweeps") << r.body;
  }
}

}  // namespace
}  // namespace phri::testing
