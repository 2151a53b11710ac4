// What the server counts about itself, for GET /metrics in the Prometheus text format (0.0.4):
// HTTP requests by route, method and status, a request latency histogram by route, the
// connections the intake refused (408, 431, 503) by status and code, training
// sample-steps (one trajectory advanced one time step by one optimizer step) and their rate.
// Thread-safe: every method may be called from any thread.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "store/store.h"

namespace phri::server {

class Telemetry {
 public:
  Telemetry();

  // One answered request; route is the route's pattern ("/api/v1/jobs/{id}"), not the path.
  void observe_request(const std::string& route, const std::string& method, int status,
                       double seconds);
  // One connection the HTTP intake refused before any handler saw its request (408
  // request_timeout, 431 headers_too_large, 503 too_many_connections).
  void observe_intake_refusal(int status, const std::string& code);
  // Training throughput, from the executor.
  void add_sample_steps(double count);
  // Sample-steps per second over the last 10 seconds.
  double sample_steps_per_second() const;

  struct Gauges {
    JobCounts jobs;
    int slots = 0;
    int busy_slots = 0;
  };
  // The exposition text of every metric.
  std::string render(const Gauges& gauges) const;

  // Upper bounds of the latency histogram's buckets, in seconds.
  static const std::vector<double>& latency_buckets();

 private:
  using Clock = std::chrono::steady_clock;
  struct Histogram {
    std::vector<uint64_t> counts;  // per bucket (not cumulative), last = +Inf
    double sum = 0;
    uint64_t total = 0;
  };
  static constexpr int kRateSeconds = 10;

  mutable std::mutex mu_;
  const Clock::time_point start_;
  std::map<std::tuple<std::string, std::string, int>, uint64_t> requests_;
  std::map<std::string, Histogram> latency_;
  std::map<std::pair<int, std::string>, uint64_t> intake_refusals_;
  double sample_steps_total_ = 0;
  // Sample-steps per whole second since start_, a ring over the last kRateSeconds + 1 seconds.
  std::array<double, kRateSeconds + 1> per_second_{};
  std::array<int64_t, kRateSeconds + 1> second_of_{};
};

}  // namespace phri::server
