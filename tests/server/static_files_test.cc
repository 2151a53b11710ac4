// The dashboard's static files and the headers of every answer, over the real binary: MIME
// types, ETag and 304, no traversal or symlink escape from the web folder, large bodies sent
// uncompressed (quickly) whatever Accept-Encoding says, the security headers, and a CORS policy
// that allows no other origin.
#include <gtest/gtest.h>

#include <chrono>

#include "raw_http.h"
#include "server_harness.h"

namespace phri::testing {
namespace {

constexpr const char* kCsp =
    "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; img-src 'self' "
    "data: blob:; connect-src 'self'; object-src 'none'; base-uri 'none'; frame-ancestors 'none'";
constexpr const char* kSecret = "SECRET-OUTSIDE-THE-WEB-ROOT";

void write_file(const fs::path& path, const std::string& bytes) {
  fs::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << bytes;
}

std::string big_script(size_t bytes) {
  std::string out;
  out.reserve(bytes + 64);
  for (int i = 0; out.size() < bytes; ++i) {
    out += "var v" + std::to_string(i) + " = Math.sqrt(" + std::to_string(i * 7919 % 10007) +
           ") + \"payload " + std::to_string(i) + "\";\n";
  }
  return out;
}

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

class StaticFilesTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new ScratchDir("static");
    const fs::path root = dir_->path() / "web";
    write_file(root / "index.html", "<!doctype html><title>t</title>");
    write_file(root / "js" / "app.js", "export const x = 1;\n");
    write_file(root / "js" / "mod.mjs", "export const y = 2;\n");
    write_file(root / "style.css", "body { color: black; }\n");
    write_file(root / "icon.svg", "<svg xmlns=\"http://www.w3.org/2000/svg\"/>");
    write_file(root / "empty.txt", "");
    write_file(root / "data.bin", "binary");
    write_file(root / ".hidden.js", kSecret);
    write_file(root / "node_modules" / "pkg" / "index.js", kSecret);
    write_file(root / "vendor" / "big.js", big_script(size_t{4} << 20));
    write_file(dir_->path() / "secret.txt", kSecret);
    write_file(dir_->path() / "secret.js", kSecret);
    fs::create_symlink(dir_->path() / "secret.js", root / "leak.js");
    fs::create_directory_symlink(dir_->path(), root / "up");
    fs::create_symlink(root / "js" / "app.js", root / "alias.js");  // stays inside: allowed
    server_ = new ServerProcess(dir_->path() / "data", {"--jobs", "1", "--web", root.string()});
    ASSERT_TRUE(server_->start()) << server_->log();
  }
  static void TearDownTestSuite() {
    delete server_;
    delete dir_;
  }
  static ScratchDir* dir_;
  static ServerProcess* server_;
};
ScratchDir* StaticFilesTest::dir_ = nullptr;
ServerProcess* StaticFilesTest::server_ = nullptr;

TEST_F(StaticFilesTest, ServesFilesWithTheirTypes) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"/", "text/html; charset=utf-8"},
      {"/index.html", "text/html; charset=utf-8"},
      {"/js/app.js", "application/javascript; charset=utf-8"},
      {"/js/mod.mjs", "application/javascript; charset=utf-8"},
      {"/style.css", "text/css; charset=utf-8"},
      {"/icon.svg", "image/svg+xml"},
      {"/alias.js", "application/javascript; charset=utf-8"},
  };
  for (const auto& [path, type] : cases) {
    Reply r = server_->get(path);
    EXPECT_EQ(r.status, 200) << path;
    EXPECT_EQ(r.header("Content-Type"), type) << path;
    EXPECT_EQ(r.header("Cache-Control"), "no-cache") << path;
    EXPECT_FALSE(r.header("ETag").empty()) << path;
  }
  EXPECT_EQ(server_->get("/js/app.js").body, "export const x = 1;\n");
  Reply empty = server_->get("/empty.txt");
  EXPECT_EQ(empty.status, 200);
  EXPECT_EQ(empty.body, "");
  // Not a dashboard type, a folder without index.html, nothing there.
  for (const char* path : {"/data.bin", "/js/", "/js", "/missing.js"}) {
    Reply r = server_->get(path);
    EXPECT_EQ(r.status, 404) << path;
    EXPECT_EQ(r.parsed()["error"]["code"], "not_found") << path;
  }
  // HEAD: the length without the body.
  RawReply head = raw_request(server_->port(),
                              "HEAD /js/app.js HTTP/1.1\r\nHost: x\r\n"
                              "Connection: close\r\n\r\n");
  EXPECT_EQ(head.status, 200);
  EXPECT_NE(head.head.find("Content-Length: 20"), std::string::npos) << head.head;
}

TEST_F(StaticFilesTest, EtagGivesNotModified) {
  Reply first = server_->get("/js/app.js");
  const std::string etag = first.header("ETag");
  ASSERT_FALSE(etag.empty());
  for (const std::string& inm : {etag, "W/" + etag, "\"other\", " + etag, std::string("*")}) {
    Reply r = server_->get("/js/app.js", {{"If-None-Match", inm}});
    EXPECT_EQ(r.status, 304) << inm;
    EXPECT_EQ(r.body, "");
    EXPECT_EQ(r.header("ETag"), etag);
  }
  EXPECT_EQ(server_->get("/js/app.js", {{"If-None-Match", "\"other\""}}).status, 200);
  // Another file has another tag; a changed file gets a new one.
  EXPECT_NE(server_->get("/js/mod.mjs").header("ETag"), etag);
  const fs::path changed = dir_->path() / "web" / "changing.js";
  write_file(changed, "a");
  const std::string before = server_->get("/changing.js").header("ETag");
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  write_file(changed, "bb");
  Reply after = server_->get("/changing.js", {{"If-None-Match", before}});
  EXPECT_EQ(after.status, 200);
  EXPECT_EQ(after.body, "bb");
  EXPECT_NE(after.header("ETag"), before);
}

TEST_F(StaticFilesTest, NoTraversalNoSymlinkEscape) {
  const std::string abs = (dir_->path() / "secret.txt").string();
  const std::vector<std::string> targets = {
      "/../secret.txt",
      "/../../../../../../etc/passwd",
      "/%2e%2e/secret.txt",
      "/%2E%2E/secret.txt",
      "/%2e%2e%2fsecret.txt",
      "/js/..%2f..%2fsecret.txt",
      "/js/%2e%2e/%2e%2e/secret.txt",
      "/..%5csecret.txt",
      "/%5c..%5csecret.txt",
      "/.%2e/secret.txt",
      "/%252e%252e/secret.txt",
      "/index.html%00.js",
      "/%00",
      "/leak.js",
      "/up/secret.js",
      "/.hidden.js",
      "/node_modules/pkg/index.js",
      "/%2Fetc%2Fpasswd",
      "//etc/passwd",
      abs,
      "/" + abs,
      "/%2F" + abs.substr(1),
      "../secret.txt",
      "http://127.0.0.1/../secret.txt",
  };
  for (const std::string& target : targets) {
    RawReply r = raw_get(server_->port(), target);
    EXPECT_GE(r.status, 400) << target << "\n" << r.head;
    EXPECT_LT(r.status, 500) << target;
    EXPECT_EQ(r.body.find(kSecret), std::string::npos) << target;
    EXPECT_EQ(r.body.find("root:"), std::string::npos) << target;
  }
  // A NUL byte in the raw request line.
  RawReply nul = raw_request(server_->port(), std::string("GET /index.html\0.js HTTP/1.1\r\n", 30) +
                                                  "Host: x\r\nConnection: close\r\n\r\n");
  EXPECT_EQ(nul.body.find(kSecret), std::string::npos);
  EXPECT_NE(nul.status, 200);
  // The server still answers.
  EXPECT_EQ(server_->get("/index.html").status, 200);
}

TEST_F(StaticFilesTest, LargeBodiesAreNotCompressed) {
  const size_t size = fs::file_size(dir_->path() / "web" / "vendor" / "big.js");
  const auto start = std::chrono::steady_clock::now();
  Reply r = server_->get("/vendor/big.js", {{"Accept-Encoding", "br, gzip, deflate"}});
  const double took = seconds_since(start);
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.header("Content-Encoding"), "");
  EXPECT_EQ(r.header("Content-Length"), std::to_string(size));
  EXPECT_EQ(r.body.size(), size);
  // Compressed by httplib at brotli quality 11 this took seconds (0.4 MB/s).
  EXPECT_LT(took, 5.0 * slowdown()) << took;

  // Range requests over the streamed file; a range beyond its end is refused, not sent short.
  Reply part = server_->get("/vendor/big.js", {{"Range", "bytes=4-9"}});
  EXPECT_EQ(part.status, 206);
  EXPECT_EQ(part.body, r.body.substr(4, 6));
  EXPECT_EQ(part.header("Content-Range"), "bytes 4-9/" + std::to_string(size));
  Reply tail = server_->get("/vendor/big.js", {{"Range", "bytes=-5"}});
  EXPECT_EQ(tail.status, 206);
  EXPECT_EQ(tail.body, r.body.substr(size - 5));
  for (const std::string& range : {"bytes=" + std::to_string(size) + "-",
                                   "bytes=0-" + std::to_string(size), std::string("bytes=9-4")}) {
    RawReply bad = raw_get(server_->port(), "/vendor/big.js", "Range: " + range + "\r\n");
    EXPECT_EQ(bad.status, 416) << range << bad.head;
    if (range != "bytes=9-4") {  // httplib refuses that one itself
      // One Content-Range, no body: nothing of the refused range is sent.
      const std::string unsatisfied = "Content-Range: bytes */" + std::to_string(size);
      EXPECT_NE(bad.head.find(unsatisfied), std::string::npos) << bad.head;
      EXPECT_EQ(bad.head.find("Content-Range:"), bad.head.find(unsatisfied)) << bad.head;
      EXPECT_EQ(bad.head.find("Content-Range:", bad.head.find(unsatisfied) + 1), std::string::npos)
          << bad.head;
      EXPECT_NE(bad.head.find("Content-Length: 0\r\n"), std::string::npos) << bad.head;
      EXPECT_TRUE(bad.body.empty());
    }
    ASSERT_EQ(server_->get("/index.html").status, 200) << "the server stopped after " << range;
  }

  // API answers, small and large, go out uncompressed too.
  Reply dataset = server_->post("/api/v1/datasets", tiny_dataset(2000));
  ASSERT_EQ(dataset.status, 201) << dataset.body;
  const std::string id = std::to_string(dataset.parsed()["id"].get<int>());
  for (const std::string& path :
       {"/api/v1/datasets/" + id + "/trajectories/0.csv",
        "/api/v1/datasets/" + id + "/trajectories/0", std::string("/api/v1/openapi.json"),
        std::string("/api/v1/health"), std::string("/metrics")}) {
    const auto t = std::chrono::steady_clock::now();
    Reply a = server_->get(path, {{"Accept-Encoding", "br, gzip"}});
    const double s = seconds_since(t);
    EXPECT_EQ(a.status, 200) << path;
    EXPECT_EQ(a.header("Content-Encoding"), "") << path;
    EXPECT_EQ(a.header("Content-Length"), std::to_string(a.body.size())) << path;
    EXPECT_LT(s, 3.0 * slowdown()) << path << " took " << s;
  }
  EXPECT_GT(server_->get("/api/v1/datasets/" + id + "/trajectories/0.csv").body.size(),
            size_t{500} << 10);
  // An API body refuses a range beyond its end the same way.
  RawReply beyond = raw_get(server_->port(), "/api/v1/datasets/" + id + "/trajectories/0.csv",
                            "Range: bytes=0-999999999\r\n");
  EXPECT_EQ(beyond.status, 416) << beyond.head;
  EXPECT_NE(beyond.head.find("Content-Length: 0\r\n"), std::string::npos) << beyond.head;
  EXPECT_EQ(server_->get("/api/v1/health").status, 200);
}

TEST_F(StaticFilesTest, SecurityHeadersOnEveryAnswer) {
  const int port = server_->port();
  const std::string host = "Host: 127.0.0.1:" + std::to_string(port) + "\r\n";
  const std::vector<std::pair<std::string, std::string>> requests = {
      {"static file", "GET /js/app.js HTTP/1.1\r\n" + host + "Connection: close\r\n\r\n"},
      {"static 304",
       "GET /js/app.js HTTP/1.1\r\n" + host + "If-None-Match: *\r\nConnection: close\r\n\r\n"},
      {"api", "GET /api/v1/health HTTP/1.1\r\n" + host + "Connection: close\r\n\r\n"},
      {"404", "GET /nothing/here HTTP/1.1\r\n" + host + "Connection: close\r\n\r\n"},
      {"405", "DELETE /api/v1/health HTTP/1.1\r\n" + host + "Connection: close\r\n\r\n"},
      {"400 body", "POST /api/v1/datasets HTTP/1.1\r\n" + host +
                       "Content-Type: application/json\r\nContent-Length: 3\r\n"
                       "Connection: close\r\n\r\n{x}"},
      {"413", "POST /api/v1/datasets HTTP/1.1\r\n" + host +
                  "Content-Type: application/json\r\nContent-Length: 999999999\r\n"
                  "Connection: close\r\n\r\n"},
      {"options", "OPTIONS /api/v1/sweeps HTTP/1.1\r\n" + host + "Connection: close\r\n\r\n"},
      {"bad request line", "BLAH\r\n\r\n"},
      {"uri too long",
       "GET /" + std::string(20000, 'a') + " HTTP/1.1\r\n" + host + "Connection: close\r\n\r\n"},
  };
  for (const auto& [what, bytes] : requests) {
    RawReply r = raw_request(port, bytes);
    ASSERT_NE(r.status, 0) << what;
    EXPECT_NE(r.head.find(std::string("\r\nContent-Security-Policy: ") + kCsp + "\r\n"),
              std::string::npos)
        << what << "\n"
        << r.head;
    EXPECT_NE(r.head.find("\r\nX-Content-Type-Options: nosniff"), std::string::npos) << what;
    EXPECT_NE(r.head.find("\r\nReferrer-Policy: no-referrer"), std::string::npos) << what;
    EXPECT_NE(r.head.find("\r\nX-Frame-Options: DENY"), std::string::npos) << what;
    EXPECT_FALSE(r.has_header("Access-Control-Allow-Origin")) << what;
  }
}

TEST_F(StaticFilesTest, NoOtherOriginIsAllowed) {
  const std::string own = "http://127.0.0.1:" + std::to_string(server_->port());
  // A preflight is answered, allowing nothing.
  for (const char* path : {"/api/v1/sweeps", "/api/v1/datasets", "/api/v1/jobs/1/cancel", "/"}) {
    RawReply r = raw_request(server_->port(),
                             std::string("OPTIONS ") + path +
                                 " HTTP/1.1\r\nHost: 127.0.0.1\r\nOrigin: http://evil.example\r\n"
                                 "Access-Control-Request-Method: POST\r\n"
                                 "Access-Control-Request-Headers: content-type, authorization\r\n"
                                 "Connection: close\r\n\r\n");
    EXPECT_EQ(r.status, 204) << path << r.head;
    EXPECT_TRUE(r.has_header("Allow")) << path;
    for (const char* h : {"Access-Control-Allow-Origin", "Access-Control-Allow-Methods",
                          "Access-Control-Allow-Headers", "Access-Control-Allow-Credentials"}) {
      EXPECT_FALSE(r.has_header(h)) << path << " " << h;
    }
  }
  // Reads carry no allowance either; a browser keeps their bodies from the other page.
  Reply read = server_->get("/api/v1/datasets", {{"Origin", "http://evil.example"}});
  EXPECT_EQ(read.status, 200);
  EXPECT_EQ(read.header("Access-Control-Allow-Origin"), "");
  // Writes from another site's page (a "simple" text/plain POST needs no preflight) are refused.
  const json before = server_->get("/api/v1/datasets").parsed()["total"];
  for (const char* origin :
       {"http://evil.example", "null", "http://127.0.0.1:1", "https://127.0.0.1.evil.example"}) {
    Reply r = server_->request("POST", "/api/v1/datasets", tiny_dataset(20).dump(), "text/plain",
                               {{"Origin", origin}});
    EXPECT_EQ(r.status, 403) << origin;
    EXPECT_EQ(r.parsed()["error"]["code"], "cross_origin") << origin;
  }
  EXPECT_EQ(server_->get("/api/v1/datasets").parsed()["total"], before);
  // The dashboard's own page may write.
  Reply mine = server_->post("/api/v1/datasets", tiny_dataset(20), {{"Origin", own}});
  EXPECT_EQ(mine.status, 201) << mine.body;
}

TEST(StaticFilesToken, CrossOriginRefusedEvenWithTheToken) {
  ScratchDir dir("static-token");
  ServerProcess server(dir.path() / "data", {"--jobs", "1", "--token", "tok"});
  ASSERT_TRUE(server.start()) << server.log();
  Reply r = server.post("/api/v1/datasets", tiny_dataset(20),
                        {{"Origin", "http://evil.example"}, {"Authorization", "Bearer tok"}});
  EXPECT_EQ(r.status, 403) << r.body;
  Reply ok = server.post("/api/v1/datasets", tiny_dataset(20), {{"Authorization", "Bearer tok"}});
  EXPECT_EQ(ok.status, 201) << ok.body;
}

}  // namespace
}  // namespace phri::testing
