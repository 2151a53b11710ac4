// Slow clients against the real binary: 64 connections that trickle their headers a byte at a
// time (half of them after a first request kept alive) must not hold the HTTP threads; reads
// from other clients stay fast meanwhile, the trickling ones are cut off at the whole-request
// deadline with 408, a request with too many header lines is refused with 431, and a bodyless
// POST without a length is answered at once.
#include <gtest/gtest.h>

#include <algorithm>
#include <iostream>
#include <memory>

#include "raw_http.h"
#include "server_harness.h"

namespace phri::testing {
namespace {

constexpr int kTricklers = 64;

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// The q-quantile (0 … 1) of the values, nearest rank.
double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const size_t rank = static_cast<size_t>(std::ceil(q * static_cast<double>(v.size())));
  return v[std::min(v.size(), std::max<size_t>(rank, 1)) - 1];
}

class SlowClients : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = std::make_unique<ServerProcess>(
        dir_.path() / "data",
        std::vector<std::string>{"--jobs", "1", "--request-timeout",
                                 std::to_string(request_timeout_s_), "--read-timeout", "20"});
    ASSERT_TRUE(server_->start()) << server_->log();
  }

  ScratchDir dir_{"slow-clients"};
  const double request_timeout_s_ = 2.5 * slowdown();
  std::unique_ptr<ServerProcess> server_;
};

TEST_F(SlowClients, TricklingConnectionsHoldNoThreadAndAreCutOffAtTheDeadline) {
  const int port = server_->port();
  const std::string host = "Host: 127.0.0.1:" + std::to_string(port) + "\r\n";
  std::vector<std::unique_ptr<RawConnection>> slow;
  for (int i = 0; i < kTricklers; ++i) {
    auto c = std::make_unique<RawConnection>(port);
    ASSERT_TRUE(c->ok());
    if (i % 2 == 1) {
      // A whole request first, the connection kept alive; then the next one trickles.
      ASSERT_TRUE(c->send("GET /api/v1/health HTTP/1.1\r\n" + host + "\r\n"));
      ASSERT_EQ(c->read_reply(10 * slowdown()).status, 200);
    }
    ASSERT_TRUE(c->send("GET /api/v1/health HTTP/1.1\r\n" + host));
    slow.push_back(std::move(c));
  }
  // Every 100 ms each slow connection sends one more byte of a header that never ends.
  std::atomic<bool> done{false};
  std::thread trickle([&] {
    while (!done) {
      for (auto& c : slow) c->send("a");
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });
  const auto started = std::chrono::steady_clock::now();
  std::vector<double> ms;
  for (int i = 0; i < 100; ++i) {
    const auto t = std::chrono::steady_clock::now();
    Reply r = server_->get("/api/v1/health");
    ms.push_back(seconds_since(t) * 1000);
    EXPECT_EQ(r.status, 200) << r.body;
  }
  const double measured_s = seconds_since(started);
  done = true;
  trickle.join();
  const double p50 = quantile(ms, 0.5), p99 = quantile(ms, 0.99);
  std::cout << "with " << kTricklers << " trickling connections: GET /api/v1/health p50 " << p50
            << " ms, p99 " << p99 << " ms, max " << quantile(ms, 1.0) << " ms over " << ms.size()
            << " requests" << std::endl;
  EXPECT_LT(p99, 50 * slowdown());
  ASSERT_LT(measured_s, request_timeout_s_) << "the reads took longer than the deadline";

  // The trickling requests end at the deadline, counted from their first byte: 408 and closed.
  int cut = 0;
  for (auto& c : slow) {
    RawReply r = c->read_reply(request_timeout_s_ + 5 * slowdown());
    if (r.status == 408 && r.body.find("\"request_timeout\"") != std::string::npos) ++cut;
    EXPECT_TRUE(r.closed || c->closed_within(2 * slowdown()));
  }
  EXPECT_EQ(cut, kTricklers);
  EXPECT_LT(seconds_since(started), request_timeout_s_ + 5 * slowdown());
  EXPECT_EQ(server_->get("/api/v1/health").status, 200);
}

TEST_F(SlowClients, ATricklingBodyIsCutOffAtTheDeadline) {
  // Headers at once, then a 1000-byte body one byte every 100 ms (100 s in all): the request's
  // deadline (the timeout plus 1 s per 64 KiB) ends it long before, holding a thread till then.
  RawConnection c(server_->port());
  ASSERT_TRUE(c.send(
      "POST /api/v1/datasets HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
      "Content-Length: 1000\r\n\r\n{"));
  const auto started = std::chrono::steady_clock::now();
  bool open = true;
  while (open && seconds_since(started) < request_timeout_s_ + 5 * slowdown()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    open = c.send(" ");
    if (open && c.closed_within(0.001)) open = false;
  }
  const double cut_after = seconds_since(started);
  std::cout << "a trickling body was cut off after " << cut_after << " s" << std::endl;
  EXPECT_FALSE(open);
  EXPECT_LT(cut_after, request_timeout_s_ + 5 * slowdown());
  EXPECT_GT(cut_after, request_timeout_s_ * 0.9);
  EXPECT_EQ(server_->get("/api/v1/datasets").parsed()["total"], 0);
}

TEST_F(SlowClients, HeaderLinesBeyondTheLimitAre431) {
  const int port = server_->port();
  auto with_headers = [&](int n) {
    std::string req = "GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n";
    for (int i = 1; i < n; ++i) req += "X-H" + std::to_string(i) + ": v\r\n";
    return raw_request(port, req + "\r\n", 10 * slowdown());
  };
  EXPECT_EQ(with_headers(100).status, 200);
  RawReply refused = with_headers(101);
  EXPECT_EQ(refused.status, 431) << refused.head;
  EXPECT_TRUE(refused.has_header("Content-Security-Policy")) << refused.head;
  const json body = json::parse(refused.body, nullptr, false);
  EXPECT_EQ(body["error"]["code"], "headers_too_large") << refused.body;
  EXPECT_EQ(with_headers(5000).status, 431);
  // Sent in many small pieces, the limit holds all the same.
  RawConnection pieces(port);
  ASSERT_TRUE(pieces.send("GET /api/v1/health HTTP/1.1\r\n"));
  for (int i = 0; i < 150 && pieces.send("X-P" + std::to_string(i) + ": v\r\n"); ++i) {
  }
  EXPECT_EQ(pieces.read_reply(10 * slowdown()).status, 431);
  EXPECT_EQ(server_->get("/api/v1/health").status, 200);
}

// A POST with neither Content-Length nor Transfer-Encoding has an empty body: it is answered
// at once, well before the request deadline (the server does not wait for the peer to close).
TEST_F(SlowClients, APostWithoutLengthHasAnEmptyBody) {
  const auto start = std::chrono::steady_clock::now();
  RawReply r = raw_request(server_->port(),
                           "POST /api/v1/jobs/999/cancel HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n",
                           10 * slowdown());
  EXPECT_EQ(r.status, 404) << r.head << r.body;
  const json body = json::parse(r.body, nullptr, false);
  EXPECT_EQ(body["error"]["field"], "id") << r.body;
  EXPECT_LT(seconds_since(start), request_timeout_s_ / 2);
}

}  // namespace
}  // namespace phri::testing
