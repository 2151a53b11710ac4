// Token authentication (--token or PHRI_TOKEN: every request but the health check needs
// Authorization: Bearer) and the loopback-only default (no listening beyond loopback without a
// token). Every route against each token: read_access_test.cc.
#include <gtest/gtest.h>

#include "server_harness.h"

namespace phri::testing {
namespace {

void expect_guarded(const ServerProcess& server, const std::string& token) {
  const httplib::Headers ok = {{"Authorization", "Bearer " + token}};
  EXPECT_EQ(server.get("/api/v1/health").status, 200);
  EXPECT_EQ(server.get("/api/v1/datasets").status, 401);  // reads need the token too
  EXPECT_EQ(server.get("/api/v1/datasets", ok).status, 200);
  EXPECT_EQ(server.get("/metrics").status, 401);
  EXPECT_EQ(server.get("/metrics", ok).status, 200);

  for (const httplib::Headers& wrong :
       {httplib::Headers{}, httplib::Headers{{"Authorization", "Bearer nope"}},
        httplib::Headers{{"Authorization", token}},
        httplib::Headers{{"Authorization", "Basic " + token}},
        httplib::Headers{{"Authorization", "Bearer " + token + "x"}}}) {
    Reply r = server.post("/api/v1/datasets", tiny_dataset(20), wrong);
    EXPECT_EQ(r.status, 401) << r.body;
    EXPECT_EQ(r.parsed()["error"]["code"], "unauthorized");
    EXPECT_EQ(r.parsed()["error"]["field"], "Authorization");
    EXPECT_EQ(r.header("WWW-Authenticate"), "Bearer");
  }
  for (const char* path : {"/api/v1/sweeps", "/api/v1/sweeps/1/cancel", "/api/v1/jobs/1/cancel",
                           "/api/v1/jobs/1/retry", "/api/v1/datasets/import"}) {
    EXPECT_EQ(server.request("POST", path, "{}").status, 401) << path;
  }
  EXPECT_EQ(server.request("PUT", "/api/v1/datasets", "{}").status, 401);
  // A huge body is refused for the token before it is read: a 401, or the connection closed
  // under the client while it was still sending.
  const int huge = server.request("POST", "/api/v1/datasets", std::string(3 << 20, ' ')).status;
  EXPECT_TRUE(huge == 401 || huge == 0) << huge;

  Reply created = server.post("/api/v1/datasets", tiny_dataset(20), ok);
  ASSERT_EQ(created.status, 201) << created.body;
  Reply sweep = server.post(
      "/api/v1/sweeps",
      {{"dataset_id", created.parsed()["id"]}, {"preset", "smoke"}, {"conditions", {"+D+A+C"}}},
      ok);
  EXPECT_EQ(sweep.status, 201) << sweep.body;
  EXPECT_EQ(server.get("/api/v1/health", ok).parsed()["auth"], true);
}

TEST(ApiAuth, TokenFromTheCommandLine) {
  ScratchDir dir("auth-flag");
  ServerProcess server(dir.path() / "data", {"--token", "s3cret-flag", "--jobs", "1"});
  ASSERT_TRUE(server.start()) << server.log();
  expect_guarded(server, "s3cret-flag");
}

TEST(ApiAuth, TokenFromTheEnvironment) {
  ScratchDir dir("auth-env");
  ServerProcess server(dir.path() / "data", {"--jobs", "1"}, {"PHRI_TOKEN=env-token-42"});
  ASSERT_TRUE(server.start()) << server.log();
  expect_guarded(server, "env-token-42");
}

TEST(ApiAuth, NoTokenMeansOpenOnLoopback) {
  ScratchDir dir("auth-none");
  ServerProcess server(dir.path() / "data", {"--jobs", "1"});
  ASSERT_TRUE(server.start()) << server.log();
  EXPECT_EQ(server.post("/api/v1/datasets", tiny_dataset(20)).status, 201);
  EXPECT_EQ(server.get("/api/v1/health").parsed()["auth"], false);
}

TEST(ApiAuth, RefusesToListenBeyondLoopbackWithoutAToken) {
  for (const char* host : {"0.0.0.0", "::", "192.0.2.1"}) {
    ScratchDir dir("auth-host");
    ServerProcess server(dir.path() / "data", {"--host", host});
    EXPECT_FALSE(server.start(20)) << host;
    EXPECT_EQ(server.wait_exit(), 2) << host;
    EXPECT_NE(server.log().find("without a token"), std::string::npos) << server.log();
  }
}

TEST(ServeOptions, OneServerPerDataFolder) {
  ScratchDir dir("one-per-folder");
  ServerProcess first(dir.path() / "data", {"--jobs", "1"});
  ASSERT_TRUE(first.start()) << first.log();
  ServerProcess second(dir.path() / "data", {"--jobs", "1"});
  EXPECT_FALSE(second.start(20));
  EXPECT_EQ(second.wait_exit(), 1);
  EXPECT_NE(second.log().find("another phri serve"), std::string::npos) << second.log();
  EXPECT_EQ(first.get("/api/v1/health").status, 200);
}

}  // namespace
}  // namespace phri::testing
