// Who may read (docs/api.md, the token paragraph): with --token, every route of the table (the very
// table the server routes with, Api::routes()) against no token, a wrong one, the read-only token
// (--read-token) and the full token, reads included; the health check's two shapes; /metrics
// behind the token unless --metrics-open; --public-read as before the token covered reads; the
// dashboard's files open; the intake's 408 and 431 counted in /metrics. A route added to the
// table without a row in kExpected fails the walk.
#include <gtest/gtest.h>

#include <map>
#include <set>

#include "api/api.h"
#include "raw_http.h"
#include "server_harness.h"

namespace phri::testing {
namespace {

constexpr const char* kToken = "full-token-3";
constexpr const char* kReadToken = "read-token-9";

// Who gets in, per route, with a token set.
enum class Want {
  kToken,    // the token; for GET the read token as well (a change with it: 403)
  kLease,    // a Slurm worker's lease token only: the server's tokens get 401
  kOpen,     // anyone (the health check, its detail for a token holder only)
  kMetrics,  // as kToken unless --metrics-open
};

// Every route of Api::routes(), "METHOD template" → who gets in.
const std::map<std::string, Want>& expected() {
  static const std::map<std::string, Want> rows = {
      {"GET /api/v1/health", Want::kOpen},
      {"GET /api/v1/openapi.json", Want::kToken},
      {"GET /api/v1/config/keys", Want::kToken},
      {"GET /api/v1/datasets", Want::kToken},
      {"POST /api/v1/datasets", Want::kToken},
      {"POST /api/v1/datasets/import", Want::kToken},
      {"GET /api/v1/datasets/{id}", Want::kToken},
      {"DELETE /api/v1/datasets/{id}", Want::kToken},
      {"GET /api/v1/datasets/{id}/trajectories", Want::kToken},
      {"GET /api/v1/datasets/{id}/trajectories/{index}.csv", Want::kToken},
      {"GET /api/v1/datasets/{id}/trajectories/{index}", Want::kToken},
      {"GET /api/v1/datasets/{id}/baselines", Want::kToken},
      {"GET /api/v1/datasets/{id}/frequencies", Want::kToken},
      {"GET /api/v1/sweeps", Want::kToken},
      {"POST /api/v1/sweeps", Want::kToken},
      {"GET /api/v1/sweeps/{id}", Want::kToken},
      {"PATCH /api/v1/sweeps/{id}", Want::kToken},
      {"DELETE /api/v1/sweeps/{id}", Want::kToken},
      {"GET /api/v1/sweeps/{id}/table", Want::kToken},
      {"GET /api/v1/sweeps/{id}/curves", Want::kToken},
      {"GET /api/v1/sweeps/{id}/separability", Want::kToken},
      {"GET /api/v1/sweeps/{id}/open-loop", Want::kToken},
      {"GET /api/v1/sweeps/{id}/table.csv", Want::kToken},
      {"GET /api/v1/sweeps/{id}/jobs.csv", Want::kToken},
      {"GET /api/v1/sweeps/{id}/metrics.csv", Want::kToken},
      {"GET /api/v1/compare", Want::kToken},
      {"POST /api/v1/sweeps/{id}/cancel", Want::kToken},
      {"GET /api/v1/jobs", Want::kToken},
      {"GET /api/v1/jobs/{id}", Want::kToken},
      {"PATCH /api/v1/jobs/{id}", Want::kToken},
      {"POST /api/v1/jobs/{id}/cancel", Want::kToken},
      {"POST /api/v1/jobs/{id}/retry", Want::kToken},
      {"GET /api/v1/jobs/{id}/metrics", Want::kToken},
      {"GET /api/v1/jobs/{id}/metrics.csv", Want::kToken},
      {"GET /api/v1/jobs/{id}/latent", Want::kToken},
      {"GET /api/v1/jobs/{id}/latent.tsv", Want::kToken},
      {"GET /api/v1/jobs/{id}/latent-meta.tsv", Want::kToken},
      {"GET /api/v1/jobs/{id}/checkpoint", Want::kToken},
      {"GET /api/v1/jobs/{id}/open-loop", Want::kToken},
      {"GET /api/v1/reservoir/free-response", Want::kToken},
      {"GET /api/v1/reservoir/frequencies", Want::kToken},
      {"GET /api/v1/reservoir/memory", Want::kToken},
      {"GET /api/v1/reservoir/memory", Want::kToken},
      {"POST /api/v1/worker/jobs/{id}/start", Want::kLease},
      {"GET /api/v1/worker/jobs/{id}/dataset", Want::kLease},
      {"GET /api/v1/worker/jobs/{id}/state", Want::kLease},
      {"PUT /api/v1/worker/jobs/{id}/state", Want::kLease},
      {"POST /api/v1/worker/jobs/{id}/epochs", Want::kLease},
      {"POST /api/v1/worker/jobs/{id}/progress", Want::kLease},
      {"PUT /api/v1/worker/jobs/{id}/checkpoint", Want::kLease},
      {"PUT /api/v1/worker/jobs/{id}/best-checkpoint", Want::kLease},
      {"POST /api/v1/worker/jobs/{id}/finish", Want::kLease},
      {"POST /api/v1/worker/jobs/{id}/fail", Want::kLease},
      {"GET /metrics", Want::kMetrics},
  };
  return rows;
}

// A route template with every parameter an id that does not exist (keeping a suffix: ".csv"),
// and a small n for the reservoir routes.
std::string fake_path(const std::string& tmpl) {
  std::string out;
  for (size_t i = 0; i < tmpl.size(); ++i) {
    if (tmpl[i] != '{') {
      out += tmpl[i];
      continue;
    }
    out += "987654";
    i = tmpl.find('}', i);
  }
  // The reservoir routes compute on every request: a small reservoir keeps the walk quick (under
  // the sanitizers too).
  if (out.rfind("/api/v1/reservoir/", 0) == 0) out += "?n=8";
  return out;
}

httplib::Headers bearer(const std::string& token) {
  return {{"Authorization", "Bearer " + token}};
}

// A body that every mutating route refuses after authentication, so that nothing is made.
constexpr const char* kInertBody = R"({"no_such_field": 1})";

using Route = server::Api::Route;

Reply send(const ServerProcess& s, const Route& route, const httplib::Headers& headers) {
  const std::string method = route.method;
  const bool mutating = method != "GET";
  return s.request(method, fake_path(route.path), mutating ? kInertBody : "", "application/json",
                   headers);
}

std::string name_of(const Route& route) {
  return std::string(route.method) + " " + route.path;
}

// The health check's keys for a token holder (and without a token set): as before reads needed it.
const std::set<std::string> kHealthDetail = {
    "status", "version", "uptime_seconds", "schema_version", "auth", "executor", "jobs"};

std::set<std::string> keys(const json& j) {
  std::set<std::string> out;
  if (j.is_object()) {
    for (const auto& [k, v] : j.items()) out.insert(k);
  }
  return out;
}

void expect_refused(const Reply& r, int status, const std::string& code, const std::string& what) {
  EXPECT_EQ(r.status, status) << what << " " << r.body;
  EXPECT_EQ(r.parsed()["error"]["code"], code) << what << " " << r.body;
  EXPECT_EQ(r.parsed()["error"]["field"], "Authorization") << what << " " << r.body;
}

// Past authentication: anything but 401 and 403 (a 404 for the fake id is fine), no fault.
void expect_admitted(const Reply& r, const std::string& what) {
  EXPECT_GT(r.status, 0) << what;
  EXPECT_NE(r.status, 401) << what << " " << r.body;
  EXPECT_NE(r.status, 403) << what << " " << r.body;
  EXPECT_LT(r.status, 500) << what << " " << r.body;
}

class ReadAccess : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new ScratchDir("read-access");
    server_ = new ServerProcess(dir_->path() / "data",
                                {"--jobs", "1", "--token", kToken, "--read-token", kReadToken});
    ASSERT_TRUE(server_->start()) << server_->log();
  }
  static void TearDownTestSuite() {
    delete server_;
    delete dir_;
  }
  static ScratchDir* dir_;
  static ServerProcess* server_;
};
ScratchDir* ReadAccess::dir_ = nullptr;
ServerProcess* ReadAccess::server_ = nullptr;

TEST_F(ReadAccess, EveryRouteHasARowAndEveryRowARoute) {
  std::set<std::string> routed;
  for (const Route& route : server::Api::routes()) {
    routed.insert(name_of(route));
    EXPECT_EQ(expected().count(name_of(route)), 1u)
        << name_of(route) << " has no row in read_access_test.cc's expected(): say who may use it";
  }
  for (const auto& [name, want] : expected()) {
    EXPECT_EQ(routed.count(name), 1u) << name << " is no longer a route";
  }
}

TEST_F(ReadAccess, EveryRouteAgainstEachToken) {
  const httplib::Headers none;
  const httplib::Headers wrong = bearer("not-the-token");
  const httplib::Headers read = bearer(kReadToken);
  const httplib::Headers full = bearer(kToken);
  int walked = 0;
  for (const Route& route : server::Api::routes()) {
    const auto row = expected().find(name_of(route));
    if (row == expected().end()) continue;  // reported by EveryRouteHasARowAndEveryRowARoute
    const std::string what = name_of(route);
    const bool mutating = std::string(route.method) != "GET";
    ++walked;
    switch (row->second) {
      case Want::kToken:
      case Want::kMetrics:
        expect_refused(send(*server_, route, none), 401, "unauthorized", what + " (no token)");
        expect_refused(send(*server_, route, wrong), 401, "unauthorized", what + " (wrong token)");
        if (mutating) {
          expect_refused(send(*server_, route, read), 403, "insufficient_token",
                         what + " (read token)");
        } else {
          expect_admitted(send(*server_, route, read), what + " (read token)");
        }
        expect_admitted(send(*server_, route, full), what + " (token)");
        break;
      case Want::kLease:
        for (const httplib::Headers& h : {none, wrong, read, full}) {
          expect_refused(send(*server_, route, h), 401, "unauthorized", what + " (lease only)");
        }
        break;
      case Want::kOpen:
        for (const httplib::Headers& h : {none, wrong, read, full}) {
          EXPECT_EQ(send(*server_, route, h).status, 200) << what;
        }
        break;
    }
  }
  EXPECT_GE(walked, 50);
}

TEST_F(ReadAccess, HeadNeedsTheTokenLikeGet) {
  const int port = server_->port();
  const auto head = [port](const std::string& path, const std::string& extra) {
    return raw_request(port, "HEAD " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\n" + extra +
                                 "Connection: close\r\n\r\n");
  };
  EXPECT_EQ(head("/api/v1/datasets", "").status, 401);
  EXPECT_EQ(head("/api/v1/jobs/987654/checkpoint", "").status, 401);
  EXPECT_EQ(
      head("/api/v1/datasets", std::string("Authorization: Bearer ") + kReadToken + "\r\n").status,
      200);
}

TEST_F(ReadAccess, HealthSaysOnlyOkWithoutAToken) {
  for (const httplib::Headers& h : {httplib::Headers{}, bearer("not-the-token")}) {
    Reply r = server_->get("/api/v1/health", h);
    ASSERT_EQ(r.status, 200);
    EXPECT_EQ(r.parsed(), json({{"status", "ok"}})) << r.body;
  }
  for (const char* token : {kReadToken, kToken}) {
    Reply r = server_->get("/api/v1/health", bearer(token));
    ASSERT_EQ(r.status, 200);
    EXPECT_EQ(keys(r.parsed()), kHealthDetail) << r.body;
    EXPECT_EQ(r.parsed()["auth"], true);
  }
}

TEST_F(ReadAccess, TheDashboardsFilesStayOpen) {
  for (const char* path :
       {"/", "/index.html", "/js/api.js", "/js/main.js", "/style.css", "/favicon.svg"}) {
    EXPECT_EQ(server_->get(path).status, 200) << path;
  }
  EXPECT_NE(server_->log().find("token required for reads and changes"), std::string::npos)
      << server_->log();
}

TEST_F(ReadAccess, ChangesWithTheReadTokenAreRefusedUnmade) {
  Reply made = server_->post("/api/v1/datasets", tiny_dataset(20), bearer(kReadToken));
  expect_refused(made, 403, "insufficient_token", "POST /datasets");
  EXPECT_NE(made.parsed()["error"]["message"].get<std::string>().find("read-only"),
            std::string::npos);
  EXPECT_EQ(server_->get("/api/v1/datasets", bearer(kReadToken)).parsed()["total"], 0);
}

TEST(ReadAccessOptions, MetricsOpenOpensMetricsAlone) {
  ScratchDir dir("read-access-metrics");
  ServerProcess server(dir.path() / "data", {"--jobs", "1", "--token", kToken, "--metrics-open"});
  ASSERT_TRUE(server.start()) << server.log();
  Reply metrics = server.get("/metrics");
  EXPECT_EQ(metrics.status, 200);
  EXPECT_NE(metrics.body.find("phri_http_requests_total"), std::string::npos);
  EXPECT_EQ(server.get("/api/v1/datasets").status, 401);
  EXPECT_EQ(server.get("/api/v1/openapi.json").status, 401);
  EXPECT_EQ(server.get("/api/v1/health").parsed(), json({{"status", "ok"}}));
  EXPECT_NE(server.log().find("/metrics open"), std::string::npos) << server.log();
}

TEST(ReadAccessOptions, PublicReadKeepsReadsOpen) {
  ScratchDir dir("read-access-public");
  ServerProcess server(dir.path() / "data", {"--jobs", "1", "--token", kToken, "--public-read"});
  ASSERT_TRUE(server.start()) << server.log();
  EXPECT_NE(server.log().find("reads open to anyone (--public-read)"), std::string::npos)
      << server.log();
  for (const Route& route : server::Api::routes()) {
    const auto row = expected().find(name_of(route));
    if (row == expected().end() || row->second == Want::kLease) continue;
    const std::string what = name_of(route) + " (public read, no token)";
    if (std::string(route.method) == "GET") {
      expect_admitted(send(server, route, {}), what);
    } else {
      expect_refused(send(server, route, {}), 401, "unauthorized", what);
    }
  }
  Reply health = server.get("/api/v1/health");
  EXPECT_EQ(keys(health.parsed()), kHealthDetail) << health.body;
  EXPECT_EQ(server.get("/metrics").status, 200);
}

TEST(ReadAccessOptions, NoTokenChangesNothing) {
  ScratchDir dir("read-access-none");
  ServerProcess server(dir.path() / "data", {"--jobs", "1"});
  ASSERT_TRUE(server.start()) << server.log();
  Reply health = server.get("/api/v1/health");
  EXPECT_EQ(keys(health.parsed()), kHealthDetail) << health.body;
  EXPECT_EQ(health.parsed()["auth"], false);
  EXPECT_EQ(server.get("/api/v1/datasets").status, 200);
  EXPECT_EQ(server.get("/metrics").status, 200);
  EXPECT_EQ(server.get("/api/v1/datasets", bearer("anything")).status, 200);
}

TEST(ReadAccessOptions, AReadTokenNeedsADifferentTokenBesideIt) {
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
           {"--read-token", kReadToken},
           {"--token", kToken, "--read-token", kToken},
           {"--token", kToken, "--read-token", kReadToken, "--public-read"}}) {
    ScratchDir dir("read-access-refused");
    ServerProcess server(dir.path() / "data", args);
    EXPECT_FALSE(server.start(20)) << args.size();
    EXPECT_EQ(server.wait_exit(), 2) << server.log();
    EXPECT_NE(server.log().find("--read-token"), std::string::npos) << server.log();
  }
}

// The intake's refusals (a request whose headers do not arrive in time, too many header lines)
// never reach a route, and are counted apart.
TEST(ReadAccessOptions, IntakeRefusalsAreCountedInMetrics) {
  ScratchDir dir("read-access-intake");
  ServerProcess server(dir.path() / "data",
                       {"--jobs", "1", "--request-timeout", "0.5", "--read-timeout", "1"});
  ASSERT_TRUE(server.start()) << server.log();
  std::string many = "GET /api/v1/health HTTP/1.1\r\nHost: x\r\n";
  for (int i = 0; i < 200; ++i) many += "X-H" + std::to_string(i) + ": v\r\n";
  EXPECT_EQ(raw_request(server.port(), many + "Connection: close\r\n\r\n").status, 431);
  RawConnection slow(server.port());
  ASSERT_TRUE(slow.send("GET /api/v1/health HTTP/1.1\r\nHost: x\r\n"));
  EXPECT_EQ(slow.read_reply(10 * slowdown()).status, 408);
  const std::string metrics = server.get("/metrics").body;
  EXPECT_NE(
      metrics.find("phri_http_intake_refusals_total{status=\"431\",code=\"headers_too_large\"} 1"),
      std::string::npos)
      << metrics;
  EXPECT_NE(
      metrics.find("phri_http_intake_refusals_total{status=\"408\",code=\"request_timeout\"} 1"),
      std::string::npos)
      << metrics;
}

}  // namespace
}  // namespace phri::testing
