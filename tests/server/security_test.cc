// The security matrix over the real binary: every mutating route without a token, with a wrong
// one and with the right one; path traversal through every download route's parameters and the
// static files; oversized bodies, headers and URIs; a slow client cut off by the read timeout
// while the server keeps answering everyone else.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>

#include "api/api.h"
#include "raw_http.h"
#include "server_harness.h"

namespace phri::testing {
namespace {

constexpr const char* kToken = "matrix-token-7";
constexpr const char* kCanary = "CANARY-NOT-TO-BE-SERVED";

// A route template with each parameter replaced by value (keeping a suffix such as ".csv").
std::string fill(const std::string& tmpl, const std::string& value) {
  std::string out;
  size_t i = 0;
  while (i < tmpl.size()) {
    if (tmpl[i] == '{') {
      const size_t close = tmpl.find('}', i);
      out += value;
      i = close + 1;
    } else {
      out += tmpl[i++];
    }
  }
  return out;
}

bool is_mutating(const std::string& method) {
  return method == "POST" || method == "PUT" || method == "PATCH" || method == "DELETE";
}

class SecurityTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new ScratchDir("security");
    fs::create_directories(dir_->path() / "data");
    std::ofstream(dir_->path() / "canary.csv") << kCanary;
    std::ofstream(dir_->path() / "data" / "canary.csv") << kCanary;
    server_ = new ServerProcess(
        dir_->path() / "data",
        {"--jobs", "1", "--token", kToken, "--read-timeout", "1", "--max-upload-mb", "1"});
    ASSERT_TRUE(server_->start()) << server_->log();
    Reply d = server_->post("/api/v1/datasets", tiny_dataset(20), auth());
    ASSERT_EQ(d.status, 201) << d.body;
  }
  static void TearDownTestSuite() {
    delete server_;
    delete dir_;
  }
  static httplib::Headers auth() { return {{"Authorization", std::string("Bearer ") + kToken}}; }
  // The same as a raw header line.
  static std::string auth_line() { return std::string("Authorization: Bearer ") + kToken + "\r\n"; }

  static void expect_nothing_leaked(const RawReply& r, const std::string& what) {
    EXPECT_GE(r.status, 400) << what << "\n" << r.head;
    EXPECT_LT(r.status, 500) << what << "\n" << r.head;
    EXPECT_EQ(r.body.find(kCanary), std::string::npos) << what;
    EXPECT_EQ(r.body.find("SQLite format"), std::string::npos) << what;
    EXPECT_EQ(r.body.find("root:"), std::string::npos) << what;
  }

  static ScratchDir* dir_;
  static ServerProcess* server_;
};
ScratchDir* SecurityTest::dir_ = nullptr;
ServerProcess* SecurityTest::server_ = nullptr;

TEST_F(SecurityTest, EveryMutatingRouteNeedsTheToken) {
  int checked = 0;
  for (const auto& route : server::Api::routes()) {
    if (!is_mutating(route.method)) continue;
    // An id that does not exist: with the token, DELETE /datasets/1 would remove the dataset the
    // later tests read.
    const std::string path = fill(route.path, "987654");
    const std::string body = "{}";
    for (const httplib::Headers& wrong :
         {httplib::Headers{}, httplib::Headers{{"Authorization", "Bearer wrong"}},
          httplib::Headers{{"Authorization", std::string("Bearer ") + kToken + "x"}},
          httplib::Headers{{"Authorization", std::string("bearer ") + kToken}},
          httplib::Headers{{"Authorization", "Bearer "}}}) {
      Reply r = server_->request(route.method, path, body, "application/json", wrong);
      EXPECT_EQ(r.status, 401) << route.method << " " << path;
      EXPECT_EQ(r.parsed()["error"]["code"], "unauthorized") << path;
    }
    Reply ok = server_->request(route.method, path, body, "application/json", auth());
    if (path.rfind("/api/v1/worker/", 0) == 0) {
      // A worker route takes only the job's lease token, never the server's.
      EXPECT_EQ(ok.status, 401) << route.method << " " << path << " " << ok.body;
      continue;
    }
    EXPECT_NE(ok.status, 401) << route.method << " " << path << " " << ok.body;
    EXPECT_GT(ok.status, 0) << path;
    EXPECT_LT(ok.status, 500) << route.method << " " << path << " " << ok.body;
    ++checked;
  }
  EXPECT_GE(checked, 6);
  // Methods no route takes are refused for the token before they are found unknown.
  for (const auto& [method, path] :
       std::vector<std::pair<const char*, const char*>>{{"PUT", "/api/v1/datasets/1"},
                                                        {"PUT", "/api/v1/jobs/1"},
                                                        {"DELETE", "/api/v1/jobs/1"},
                                                        {"PATCH", "/api/v1/datasets/1"}}) {
    EXPECT_EQ(server_->request(method, path, "{}").status, 401) << method << " " << path;
    EXPECT_EQ(server_->request(method, path, "{}", "application/json", auth()).status, 405)
        << method << " " << path;
  }
  RawReply patch = raw_request(server_->port(),
                               "PATCH /api/v1/jobs/1 HTTP/1.1\r\nHost: x\r\nContent-Length: 2\r\n"
                               "Connection: close\r\n\r\n{}");
  EXPECT_EQ(patch.status, 401);
}

TEST_F(SecurityTest, NoTraversalThroughAnyDownloadRoute) {
  const std::vector<std::string> values = {
      "..",
      "%2e%2e",
      "%2E%2E",
      "..%2f..%2fcanary",
      "%2e%2e%2f%2e%2e%2f%2e%2e%2fcanary",
      "..%2f..%2f..%2fphri.db",
      "..%5c..%5ccanary",
      "%00",
      "1%00",
      "0%00.csv",
      "%2Fetc%2Fpasswd",
      "%2F..%2F..%2F..%2Fetc%2Fpasswd",
      "1%2f..%2f..%2fcanary",
      "-1",
      "+1",
      "0x1",
      "1e3",
      "%201",
      "99999999999999999999999999",
      "1;ls",
      "%252e%252e",
  };
  int routes = 0;
  for (const auto& route : server::Api::routes()) {
    const std::string tmpl = route.path;
    if (std::string(route.method) != "GET" || tmpl.find('{') == std::string::npos) continue;
    ++routes;
    for (const std::string& v : values) {
      // Each parameter in turn; the others name what exists (dataset 1, trajectory 0).
      const size_t first = tmpl.find('{');
      const size_t second = tmpl.find('{', first + 1);
      std::vector<std::string> targets = {fill(tmpl, v)};
      if (second != std::string::npos) {
        const std::string head = tmpl.substr(0, second);
        targets.push_back(fill(head, "1") + fill(tmpl.substr(second), v));
      }
      for (const std::string& target : targets) {
        expect_nothing_leaked(raw_get(server_->port(), target, auth_line()), target);
      }
    }
  }
  EXPECT_GE(routes, 14);
  // Absolute paths, with and without the route prefix, and the static files.
  const std::string abs = (dir_->path() / "canary.csv").string();
  for (const std::string& target : std::vector<std::string>{
           abs, "/api/v1/datasets/1/trajectories/" + abs, "/api/v1/jobs/1/checkpoint/" + abs,
           "/api/v1/../../canary.csv", "/api/v1/datasets/1/trajectories/../../../../canary.csv",
           std::string("/../canary.csv"), std::string("/%2e%2e/%2e%2e/canary.csv"),
           std::string("/../data/phri.db"), std::string("/%2e%2e%2fdata%2fphri.db"),
           std::string("/index.html%00"), std::string("/js/%2e%2e/%2e%2e/README.md")}) {
    expect_nothing_leaked(raw_get(server_->port(), target, auth_line()), target);
  }
  static const char kNulLine[] =
      "GET /api/v1/datasets/1/trajectories/0\0../../canary.csv HTTP/1.1\r\n";
  const std::string nul_line(kNulLine, sizeof kNulLine - 1);
  RawReply nul = raw_request(server_->port(),
                             nul_line + "Host: x\r\n" + auth_line() + "Connection: close\r\n\r\n");
  EXPECT_EQ(nul.body.find(kCanary), std::string::npos);
  // What is there is still served.
  EXPECT_EQ(server_->get("/api/v1/datasets/1/trajectories/0.csv", auth()).status, 200);
}

TEST_F(SecurityTest, OversizedBodiesHeadersAndUris) {
  const int port = server_->port();
  const std::string host = "Host: 127.0.0.1\r\n";
  // A JSON body over 1 MiB: read, refused with a clean answer.
  Reply big = server_->request("POST", "/api/v1/datasets", std::string(3 << 20, ' '),
                               "application/json", auth());
  EXPECT_EQ(big.status, 413);
  EXPECT_EQ(big.parsed()["error"]["code"], "payload_too_large");
  // A body far too large to read: refused from its Content-Length, the connection closed.
  RawConnection huge(port);
  ASSERT_TRUE(huge.send("POST /api/v1/datasets HTTP/1.1\r\n" + host + "Authorization: Bearer " +
                        kToken +
                        "\r\nContent-Type: application/json\r\n"
                        "Content-Length: 107374182400\r\n\r\n{\"name\":"));
  RawReply refused = huge.read_reply(10);
  EXPECT_EQ(refused.status, 413);
  EXPECT_TRUE(huge.closed_within(15 * slowdown()));
  // Uploads over --max-upload-mb 1.
  Reply upload = server_->request("POST", "/api/v1/datasets/import", std::string(2 << 20, 'x'),
                                  "application/gzip", auth());
  EXPECT_TRUE(upload.status == 413 || upload.status == 0) << upload.status;
  // 40 chunks of 64 KiB, over both limits.
  const auto chunked_post = [&](const std::string& path, const std::string& type, char filler) {
    std::string bytes = "POST " + path + " HTTP/1.1\r\n" + host + "Authorization: Bearer " +
                        kToken + "\r\nContent-Type: " + type +
                        "\r\nTransfer-Encoding: chunked\r\nConnection: close\r\n\r\n";
    for (int i = 0; i < 40; ++i) bytes += "10000\r\n" + std::string(0x10000, filler) + "\r\n";
    return bytes + "0\r\n\r\n";
  };
  // A chunked upload over it: refused as it arrives, the rest left unread.
  RawReply streamed =
      raw_request(port, chunked_post("/api/v1/datasets/import", "application/gzip", 'x'));
  EXPECT_EQ(streamed.status, 413) << streamed.head;
  EXPECT_EQ(server_->get("/api/v1/health").status, 200);
  // A chunked body over the JSON limit.
  RawReply chunk = raw_request(port, chunked_post("/api/v1/datasets", "application/json", ' '));
  EXPECT_EQ(chunk.status, 413) << chunk.head;
  // A header line over httplib's 8 KiB, a great many headers, a URI over 8 KiB.
  RawReply long_header = raw_request(port, "GET /api/v1/health HTTP/1.1\r\n" + host +
                                               "X-Big: " + std::string(64 << 10, 'a') +
                                               "\r\nConnection: close\r\n\r\n");
  EXPECT_TRUE(long_header.status == 0 || (long_header.status >= 400 && long_header.status < 500))
      << long_header.head;
  std::string many = "GET /api/v1/health HTTP/1.1\r\n" + host;
  for (int i = 0; i < 5000; ++i) many += "X-H" + std::to_string(i) + ": v\r\n";
  RawReply many_headers = raw_request(port, many + "Connection: close\r\n\r\n");
  EXPECT_TRUE(many_headers.status == 0 || many_headers.status == 431) << many_headers.head;
  RawReply long_uri =
      raw_get(port, "/api/v1/datasets?name=" + std::string(20000, 'a'), auth_line());
  EXPECT_EQ(long_uri.status, 414) << long_uri.head;
  // Nothing of that was stored, and the server answers as before.
  EXPECT_EQ(server_->get("/api/v1/datasets", auth()).parsed()["total"], 1);
  EXPECT_EQ(server_->get("/api/v1/health").status, 200);
}

TEST_F(SecurityTest, SlowClientIsCutOffOthersAreServed) {
  const int port = server_->port();
  // Silent mid-headers for longer than the read timeout (1 s): answered 408 after about a
  // second, and closed.
  RawConnection silent(port);
  ASSERT_TRUE(silent.send("GET /api/v1/health HTTP/1.1\r\nHo"));
  const auto start = std::chrono::steady_clock::now();
  RawReply cut = silent.read_reply(10 * slowdown());
  EXPECT_EQ(cut.status, 408) << cut.head;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
            3.0 * slowdown());
  EXPECT_TRUE(silent.closed_within(10 * slowdown()));
  // Silent mid-request-line and mid-body: closed.
  RawConnection half_line(port);
  ASSERT_TRUE(half_line.send("GET /api/v1/hea"));
  EXPECT_TRUE(half_line.closed_within(10 * slowdown()));
  RawConnection half_body(port);
  ASSERT_TRUE(half_body.send(std::string("POST /api/v1/datasets HTTP/1.1\r\nHost: x\r\n") +
                             "Authorization: Bearer " + kToken +
                             "\r\nContent-Type: application/json\r\nContent-Length: 100\r\n\r\n{"));
  EXPECT_TRUE(half_body.closed_within(15 * slowdown()));

  // Byte by byte, each within the timeout: the slow clients are answered in the end while the
  // server keeps answering others promptly.
  std::atomic<int> slow_ok{0};
  std::vector<std::thread> slow;
  for (int c = 0; c < 4; ++c) {
    slow.emplace_back([port, &slow_ok] {
      RawConnection conn(port);
      const std::string req = "GET /api/v1/health HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n";
      for (char ch : req) {
        if (!conn.send(std::string(1, ch))) return;
        std::this_thread::sleep_for(std::chrono::milliseconds(40));
      }
      if (conn.read_reply(10).status == 200) ++slow_ok;
    });
  }
  for (int i = 0; i < 20; ++i) {
    const auto t = std::chrono::steady_clock::now();
    EXPECT_EQ(server_->get("/api/v1/datasets", auth()).status, 200);
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count(),
              0.5 * slowdown());
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  for (std::thread& t : slow) t.join();
  EXPECT_EQ(slow_ok, 4);
}

// Found by the request fuzz target: a JSON number beyond double made a 500.
TEST_F(SecurityTest, NumberOverflowInABodyIsInvalidJson) {
  for (const char* path : {"/api/v1/sweeps", "/api/v1/datasets"}) {
    for (const char* body : {"999e999cccll}", R"({"name":1e999})", "[-1e400]"}) {
      Reply r = server_->request("POST", path, body, "application/json", auth());
      EXPECT_EQ(r.status, 400) << path << " " << body << " " << r.body;
      EXPECT_EQ(r.parsed()["error"]["code"], "invalid_json") << r.body;
    }
  }
}

TEST(QueueLimit, SweepsBeyondTheLimitGet429) {
  ScratchDir dir("queue-limit");
  ServerProcess server(dir.path() / "data", {"--jobs", "1", "--max-queued-jobs", "3"});
  ASSERT_TRUE(server.start()) << server.log();
  ASSERT_EQ(server.post("/api/v1/datasets", tiny_dataset(20)).status, 201);
  const json sweep = {{"dataset_id", 1}, {"preset", "smoke"}, {"num_seeds", 1}};
  Reply first = server.post("/api/v1/sweeps", sweep);  // 8 jobs: the queue is now full
  ASSERT_EQ(first.status, 201) << first.body;
  Reply refused = server.post("/api/v1/sweeps", sweep);
  EXPECT_EQ(refused.status, 429) << refused.body;
  EXPECT_EQ(refused.parsed()["error"]["code"], "too_many_queued");
  EXPECT_EQ(refused.header("Retry-After"), "30");
  EXPECT_EQ(server.get("/api/v1/sweeps").parsed()["total"], 1);
  // Reads and other writes go on; once the queue drains, sweeps are taken again.
  EXPECT_EQ(server.post("/api/v1/sweeps/1/cancel", json::object()).status, 200);
  Reply later = server.post("/api/v1/sweeps", sweep);
  EXPECT_EQ(later.status, 201) << later.body;
}

}  // namespace
}  // namespace phri::testing
