// Bad input never gets a 5xx or a crash: malformed JSON, unknown fields, wrong types,
// out-of-range values, unknown ids and routes, methods, oversized bodies — each a 4xx with
// {"error": {"code", "message", "field"}} naming the field.
#include <gtest/gtest.h>

#include "server_harness.h"

namespace phri::testing {
namespace {

struct Case {
  std::string method;
  std::string path;
  std::string body;  // JSON text (or anything) for POST
  int status;
  std::string code;
  std::string field;  // "" : not checked; "-": null
};

class ApiErrorsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = std::make_unique<ServerProcess>(dir_.path() / "data",
                                              std::vector<std::string>{"--jobs", "1"});
    ASSERT_TRUE(server_->start()) << server_->log();
    Reply d = server_->post("/api/v1/datasets", tiny_dataset(20));
    ASSERT_EQ(d.status, 201) << d.body;
    dataset_ = d.parsed()["id"].get<int64_t>();
  }

  void check(const Case& c) {
    SCOPED_TRACE(c.method + " " + c.path + " " + c.body.substr(0, 200));
    Reply r = server_->request(c.method, c.path, c.body, "application/json");
    ASSERT_EQ(r.status, c.status) << r.body;
    const json e = r.parsed();
    ASSERT_TRUE(e.is_object()) << r.body;
    ASSERT_TRUE(e.contains("error")) << r.body;
    EXPECT_TRUE(e["error"]["message"].is_string());
    EXPECT_TRUE(e["error"].contains("field"));
    EXPECT_EQ(e["error"]["code"], c.code) << r.body;
    if (c.field == "-") {
      EXPECT_TRUE(e["error"]["field"].is_null()) << r.body;
    } else if (!c.field.empty()) {
      EXPECT_EQ(e["error"]["field"], c.field) << r.body;
    }
  }

  std::string sweep(const json& extra) {
    json body = {{"dataset_id", dataset_}, {"preset", "smoke"}};
    body.update(extra);
    return body.dump();
  }

  ScratchDir dir_{"api-errors"};
  std::unique_ptr<ServerProcess> server_;
  int64_t dataset_ = 0;
};

TEST_F(ApiErrorsTest, MalformedBodies) {
  const std::vector<Case> cases = {
      {"POST", "/api/v1/datasets", "{", 400, "invalid_json", "body"},
      {"POST", "/api/v1/datasets", "", 400, "invalid_json", "body"},
      {"POST", "/api/v1/datasets", "{\"simulator\": {}} trailing", 400, "invalid_json", "body"},
      {"POST", "/api/v1/datasets", "[1, 2]", 400, "wrong_type", "body"},
      {"POST", "/api/v1/datasets", "\"text\"", 400, "wrong_type", "body"},
      {"POST", "/api/v1/sweeps", "{\"dataset_id\": 1,}", 400, "invalid_json", "body"},
      {"POST", "/api/v1/sweeps", "\xff\xfe{}", 400, "invalid_json", "body"},
  };
  for (const Case& c : cases) check(c);
}

TEST_F(ApiErrorsTest, UnknownFieldsAreRefusedByName) {
  const std::vector<Case> cases = {
      {"POST", "/api/v1/datasets", R"({"simulator": {}, "bogus": 1})", 400, "unknown_field",
       "bogus"},
      {"POST", "/api/v1/datasets", R"({"simulator": {"seed": 1, "noise": 2}})", 400,
       "unknown_field", "simulator.noise"},
      {"POST", "/api/v1/sweeps", sweep({{"colour", "red"}}), 400, "unknown_field", "colour"},
      {"POST", "/api/v1/sweeps", sweep({{"config", {{"epochz", 2}}}}), 400, "unknown_field",
       "config.epochz"},
      {"GET", "/api/v1/jobs?sweep=1", "", 400, "unknown_field", "sweep"},
      {"GET", "/api/v1/datasets/1?verbose=1", "", 400, "unknown_field", "verbose"},
  };
  for (const Case& c : cases) check(c);
}

TEST_F(ApiErrorsTest, WrongTypes) {
  const std::vector<Case> cases = {
      {"POST", "/api/v1/datasets", R"({"simulator": 5})", 400, "wrong_type", "simulator"},
      {"POST", "/api/v1/datasets", R"({"name": 5, "simulator": {}})", 400, "wrong_type", "name"},
      {"POST", "/api/v1/datasets", R"({"simulator": {"seed": "1"}})", 400, "wrong_type",
       "simulator.seed"},
      {"POST", "/api/v1/datasets", R"({"simulator": {"steps": 2.5}})", 400, "wrong_type",
       "simulator.steps"},
      {"POST", "/api/v1/datasets", R"({"simulator": {"per_condition": "11,3,3"}})", 400,
       "wrong_type", "simulator.per_condition"},
      {"POST", "/api/v1/datasets", R"({"simulator": {"per_condition": [1, true, 1]}})", 400,
       "wrong_type", "simulator.per_condition[1]"},
      {"POST", "/api/v1/datasets", R"({"simulator": {"stance": 1}})", 400, "wrong_type",
       "simulator.stance"},
      {"POST", "/api/v1/datasets", R"({"simulator": {"stance": ["arm"]}})", 400, "wrong_type",
       "simulator.stance"},
      {"POST", "/api/v1/sweeps", sweep({{"dataset_id", "1"}}), 400, "wrong_type", "dataset_id"},
      {"POST", "/api/v1/sweeps", sweep({{"conditions", "+D+A+C"}}), 400, "wrong_type",
       "conditions"},
      {"POST", "/api/v1/sweeps", sweep({{"conditions", {1}}}), 400, "wrong_type", "conditions[0]"},
      {"POST", "/api/v1/sweeps", sweep({{"seeds", {0, 1.5}}}), 400, "wrong_type", "seeds[1]"},
      {"POST", "/api/v1/sweeps", sweep({{"seeds", 3}}), 400, "wrong_type", "seeds"},
      {"POST", "/api/v1/sweeps", sweep({{"num_seeds", "2"}}), 400, "wrong_type", "num_seeds"},
      {"POST", "/api/v1/sweeps", sweep({{"config", {{"epochs", "2"}}}}), 400, "invalid_argument",
       "config.epochs"},
      {"POST", "/api/v1/sweeps", sweep({{"config", 3}}), 400, "invalid_argument", "config"},
      {"POST", "/api/v1/sweeps", sweep({{"preset", 7}}), 400, "wrong_type", "preset"},
      {"GET", "/api/v1/jobs?limit=ten", "", 400, "wrong_type", "limit"},
      {"GET", "/api/v1/jobs?sweep_id=x", "", 400, "wrong_type", "sweep_id"},
  };
  for (const Case& c : cases) check(c);
}

TEST_F(ApiErrorsTest, OutOfRangeAndInvalidValues) {
  const std::vector<Case> cases = {
      {"POST", "/api/v1/datasets", R"({"simulator": {"steps": 1}})", 400, "out_of_range",
       "simulator.steps"},
      {"POST", "/api/v1/datasets", R"({"simulator": {"seed": -1}})", 400, "out_of_range",
       "simulator.seed"},
      {"POST", "/api/v1/datasets", R"({"simulator": {"per_condition": [0, 1, 1]}})", 400,
       "out_of_range", "simulator.per_condition[0]"},
      {"POST", "/api/v1/datasets", R"({"simulator": {"per_condition": [1, 1]}})", 400, "wrong_type",
       "simulator.per_condition"},
      {"POST", "/api/v1/datasets", R"({"simulator": {"per_condition": [1000, 3, 3]}})", 400,
       "out_of_range", "simulator.per_condition"},
      {"POST", "/api/v1/datasets", R"({"simulator": {"steps": 1e300}})", 400, "out_of_range",
       "simulator.steps"},
      {"POST", "/api/v1/datasets", R"({"name": "a\u0001b", "simulator": {}})", 400,
       "invalid_argument", "name"},
      {"POST", "/api/v1/datasets",
       "{\"name\": \"" + std::string(300, 'x') + "\", \"simulator\": {}}", 400, "out_of_range",
       "name"},
      {"POST", "/api/v1/sweeps", sweep({{"preset", "huge"}}), 400, "invalid_argument", "preset"},
      {"POST", "/api/v1/sweeps", sweep({{"conditions", json::array()}}), 400, "wrong_type",
       "conditions"},
      {"POST", "/api/v1/sweeps", sweep({{"conditions", {"+X+A+C"}}}), 400, "invalid_argument",
       "conditions[0]"},
      {"POST", "/api/v1/sweeps", sweep({{"conditions", {"+D+A+C", "+D+A+C"}}}), 400,
       "invalid_argument", "conditions[1]"},
      {"POST", "/api/v1/sweeps", sweep({{"seeds", {-1}}}), 400, "out_of_range", "seeds[0]"},
      {"POST", "/api/v1/sweeps", sweep({{"seeds", {4, 4}}}), 400, "invalid_argument", "seeds[1]"},
      {"POST", "/api/v1/sweeps", sweep({{"seeds", {1}}, {"num_seeds", 2}}), 400, "invalid_argument",
       "num_seeds"},
      {"POST", "/api/v1/sweeps", sweep({{"num_seeds", 0}}), 400, "out_of_range", "num_seeds"},
      {"POST", "/api/v1/sweeps", sweep({{"num_seeds", 100000}}), 400, "out_of_range", "num_seeds"},
      {"POST", "/api/v1/sweeps", sweep({{"config", {{"lr", -1}}}}), 400, "invalid_argument",
       "config.lr"},
      {"POST", "/api/v1/sweeps", sweep({{"config", {{"epochs", 0}}}}), 400, "invalid_argument",
       "config.epochs"},
      {"POST", "/api/v1/sweeps", sweep({{"config", {{"optimizer", "sgd"}}}}), 400,
       "invalid_argument", "config.optimizer"},
      {"POST", "/api/v1/sweeps", sweep({{"config", {{"state_dim", 0}}}}), 400, "invalid_argument",
       "config.state_dim"},
      {"POST", "/api/v1/sweeps", sweep({{"config", {{"state_dim", 33}}}}), 400, "invalid_argument",
       "config.state_dim"},
      {"POST", "/api/v1/sweeps", sweep({{"config", {{"state_dim", "6"}}}}), 400, "invalid_argument",
       "config.state_dim"},
      {"POST", "/api/v1/datasets", R"({"simulator": {"stance": "left"}})", 400, "invalid_argument",
       "simulator.stance"},
      {"POST", "/api/v1/datasets", R"({"simulator": {"stance": ""}})", 400, "invalid_argument",
       "simulator.stance"},
      {"POST", "/api/v1/sweeps", sweep({{"dataset_id", 0}}), 400, "out_of_range", "dataset_id"},
      {"POST", "/api/v1/sweeps", json{{"preset", "smoke"}}.dump(), 400, "missing_field",
       "dataset_id"},
      {"POST", "/api/v1/datasets", "{}", 400, "missing_field", "simulator"},
      {"GET", "/api/v1/jobs?limit=0", "", 400, "out_of_range", "limit"},
      {"GET", "/api/v1/jobs?limit=501", "", 400, "out_of_range", "limit"},
      {"GET", "/api/v1/sweeps?offset=-1", "", 400, "out_of_range", "offset"},
      {"GET", "/api/v1/sweeps?state=done", "", 400, "invalid_argument", "state"},
      {"GET", "/api/v1/jobs?state=waiting", "", 400, "invalid_argument", "state"},
      {"GET", "/api/v1/reservoir/free-response?n=0", "", 400, "out_of_range", "n"},
      {"GET", "/api/v1/reservoir/free-response?n=100000", "", 400, "out_of_range", "n"},
      {"GET", "/api/v1/reservoir/free-response?inputs=65", "", 400, "out_of_range", "inputs"},
      {"GET", "/api/v1/reservoir/free-response?seed=x", "", 400, "wrong_type", "seed"},
      {"GET", "/api/v1/reservoir/free-response?kind=quantum", "", 400, "invalid_argument", "kind"},
  };
  for (const Case& c : cases) check(c);
}

TEST_F(ApiErrorsTest, UnknownIdsRoutesAndMethods) {
  const std::string d = std::to_string(dataset_);
  const std::vector<Case> cases = {
      {"GET", "/api/v1/datasets/999", "", 404, "not_found", "id"},
      {"GET", "/api/v1/datasets/abc", "", 404, "not_found", "id"},
      {"GET", "/api/v1/datasets/-1", "", 404, "not_found", "id"},
      {"GET", "/api/v1/datasets/99999999999999999999999", "", 404, "not_found", "id"},
      {"GET", "/api/v1/datasets/999/trajectories", "", 404, "not_found", "id"},
      {"GET", "/api/v1/datasets/" + d + "/trajectories/24", "", 404, "not_found", "index"},
      {"GET", "/api/v1/datasets/" + d + "/trajectories/x.csv", "", 404, "not_found", "index"},
      {"GET", "/api/v1/sweeps/999", "", 404, "not_found", "id"},
      {"GET", "/api/v1/sweeps/999/table", "", 404, "not_found", "id"},
      {"GET", "/api/v1/sweeps/999/curves", "", 404, "not_found", "id"},
      {"POST", "/api/v1/sweeps/999/cancel", "", 404, "not_found", "id"},
      {"GET", "/api/v1/jobs/999", "", 404, "not_found", "id"},
      {"GET", "/api/v1/jobs/999/metrics", "", 404, "not_found", "id"},
      {"GET", "/api/v1/jobs/999/checkpoint", "", 404, "not_found", "id"},
      {"POST", "/api/v1/jobs/999/cancel", "", 404, "not_found", "id"},
      {"POST", "/api/v1/jobs/999/retry", "", 404, "not_found", "id"},
      {"GET", "/api/v1/jobs?sweep_id=999", "", 404, "not_found", "sweep_id"},
      {"POST", "/api/v1/sweeps", sweep({{"dataset_id", 999}}), 404, "not_found", "dataset_id"},
      {"GET", "/api/v1/nothing", "", 404, "not_found", "path"},
      {"GET", "/api/v2/health", "", 404, "not_found", "path"},
      {"PUT", "/api/v1/datasets", "{}", 405, "method_not_allowed", "method"},
      {"DELETE", "/api/v1/jobs/1", "", 405, "method_not_allowed", "method"},
      {"POST", "/api/v1/health", "{}", 405, "method_not_allowed", "method"},
  };
  for (const Case& c : cases) check(c);
  Reply r = server_->request("PUT", "/api/v1/datasets", "{}");
  EXPECT_EQ(r.header("Allow"), "GET, POST");
}

TEST_F(ApiErrorsTest, OversizedBodies) {
  const std::string big = "{\"name\": \"" + std::string(size_t{2} << 20, 'x') + "\"}";
  check({"POST", "/api/v1/sweeps", big, 413, "payload_too_large", "body"});
  check({"POST", "/api/v1/datasets", big, 413, "payload_too_large", "body"});
}

TEST_F(ApiErrorsTest, StateConflicts) {
  Reply s = server_->post("/api/v1/sweeps", json::parse(sweep({{"conditions", {"+D+A+C"}}})));
  ASSERT_EQ(s.status, 201) << s.body;
  const std::string job = "/api/v1/jobs/" + std::to_string(s.parsed()["jobs"][0].get<int64_t>());
  ASSERT_TRUE(server_->wait_for(job, [](const json& j) { return j["state"] == "succeeded"; }));
  check({"POST", job + "/retry", "", 409, "conflict", "id"});
  check({"POST", job + "/cancel", "", 409, "conflict", "id"});
  Reply latent =
      server_->get("/api/v1/jobs/" + std::to_string(s.parsed()["jobs"][0].get<int64_t>()) +
                   "/latent?split=sideways");
  EXPECT_EQ(latent.status, 400);
  EXPECT_EQ(latent.parsed()["error"]["field"], "split");
}

TEST_F(ApiErrorsTest, ServerStaysUpAndAnswersNoFiveHundreds) {
  // A scatter of odd requests after which the server still answers.
  for (const char* path :
       {"/api/v1/jobs/%00", "/api/v1/jobs/1%2F2", "/api/v1//jobs", "/api/v1/jobs/",
        "/api/v1/datasets/1/trajectories/%2e%2e", "/../../etc/passwd", "/api/v1/jobs/1e3",
        "/api/v1/jobs?limit=1&limit=2", "/api/v1/sweeps?state=%ff"}) {
    Reply r = server_->get(path);
    EXPECT_GE(r.status, 200) << path;
    EXPECT_LT(r.status, 500) << path << " " << r.body;
  }
  Reply prom = server_->get("/metrics");
  EXPECT_EQ(prom.body.find("status=\"5"), std::string::npos) << prom.body;
  EXPECT_EQ(server_->get("/api/v1/health").status, 200);
}

}  // namespace
}  // namespace phri::testing
