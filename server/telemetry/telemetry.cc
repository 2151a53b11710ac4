#include "telemetry/telemetry.h"

#include <cstdio>
#include <sstream>

namespace phri::server {
namespace {

// Label values escape backslash, double quote and newline.
std::string label(const std::string& v) {
  std::string out;
  for (char c : v) {
    if (c == '\\' || c == '"') {
      out += '\\';
      out += c;
    } else if (c == '\n') {
      out += "\\n";
    } else {
      out += c;
    }
  }
  return out;
}

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

}  // namespace

Telemetry::Telemetry() : start_(Clock::now()) {
  second_of_.fill(-1);
}

const std::vector<double>& Telemetry::latency_buckets() {
  static const std::vector<double> buckets = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05,
                                              0.1,    0.25,  0.5,    1,     2.5,  5,     10};
  return buckets;
}

void Telemetry::observe_intake_refusal(int status, const std::string& code) {
  std::lock_guard<std::mutex> lock(mu_);
  ++intake_refusals_[{status, code}];
}

void Telemetry::observe_request(const std::string& route, const std::string& method, int status,
                                double seconds) {
  const std::vector<double>& bounds = latency_buckets();
  size_t bucket = 0;
  while (bucket < bounds.size() && seconds > bounds[bucket]) ++bucket;
  std::lock_guard<std::mutex> lock(mu_);
  ++requests_[{route, method, status}];
  Histogram& h = latency_[route];
  if (h.counts.empty()) h.counts.assign(bounds.size() + 1, 0);
  ++h.counts[bucket];
  h.sum += seconds;
  ++h.total;
}

void Telemetry::add_sample_steps(double count) {
  const int64_t second =
      std::chrono::duration_cast<std::chrono::seconds>(Clock::now() - start_).count();
  const size_t slot = static_cast<size_t>(second % (kRateSeconds + 1));
  std::lock_guard<std::mutex> lock(mu_);
  sample_steps_total_ += count;
  if (second_of_[slot] != second) {
    second_of_[slot] = second;
    per_second_[slot] = 0;
  }
  per_second_[slot] += count;
}

double Telemetry::sample_steps_per_second() const {
  const int64_t now =
      std::chrono::duration_cast<std::chrono::seconds>(Clock::now() - start_).count();
  std::lock_guard<std::mutex> lock(mu_);
  // The last kRateSeconds whole seconds, leaving out the current, partial one.
  double sum = 0;
  for (size_t i = 0; i < per_second_.size(); ++i) {
    if (second_of_[i] >= now - kRateSeconds && second_of_[i] < now) sum += per_second_[i];
  }
  const int64_t seconds = std::min<int64_t>(kRateSeconds, now);
  return seconds > 0 ? sum / static_cast<double>(seconds) : 0.0;
}

std::string Telemetry::render(const Gauges& g) const {
  const double rate = sample_steps_per_second();
  std::ostringstream out;
  out << "# HELP phri_jobs Jobs by state.\n# TYPE phri_jobs gauge\n";
  const std::pair<const char*, int64_t> states[] = {{"queued", g.jobs.queued},
                                                    {"running", g.jobs.running},
                                                    {"succeeded", g.jobs.succeeded},
                                                    {"failed", g.jobs.failed},
                                                    {"cancelled", g.jobs.cancelled}};
  for (const auto& [name, n] : states) out << "phri_jobs{state=\"" << name << "\"} " << n << "\n";
  out << "# HELP phri_queue_depth Jobs waiting for an executor slot.\n"
      << "# TYPE phri_queue_depth gauge\nphri_queue_depth " << g.jobs.queued << "\n";
  out << "# HELP phri_executor_slots Jobs the executor trains at once.\n"
      << "# TYPE phri_executor_slots gauge\nphri_executor_slots " << g.slots << "\n";
  out << "# HELP phri_executor_busy_slots Slots training a job now.\n"
      << "# TYPE phri_executor_busy_slots gauge\nphri_executor_busy_slots " << g.busy_slots << "\n";
  std::lock_guard<std::mutex> lock(mu_);
  out << "# HELP phri_training_sample_steps_total Trajectory time steps trained (one optimizer "
         "step each, summed over the batch).\n"
      << "# TYPE phri_training_sample_steps_total counter\nphri_training_sample_steps_total "
      << number(sample_steps_total_) << "\n";
  out << "# HELP phri_training_sample_steps_per_second Training sample-steps per second over the "
         "last 10 s.\n"
      << "# TYPE phri_training_sample_steps_per_second gauge\n"
      << "phri_training_sample_steps_per_second " << number(rate) << "\n";
  out << "# HELP phri_http_requests_total HTTP requests answered, by route, method and status.\n"
      << "# TYPE phri_http_requests_total counter\n";
  for (const auto& [key, n] : requests_) {
    const auto& [route, method, status] = key;
    out << "phri_http_requests_total{route=\"" << label(route) << "\",method=\"" << label(method)
        << "\",status=\"" << status << "\"} " << n << "\n";
  }
  out << "# HELP phri_http_intake_refusals_total Connections refused before a request was read "
         "whole, by status and code.\n"
      << "# TYPE phri_http_intake_refusals_total counter\n";
  for (const auto& [key, n] : intake_refusals_) {
    out << "phri_http_intake_refusals_total{status=\"" << key.first << "\",code=\""
        << label(key.second) << "\"} " << n << "\n";
  }
  out << "# HELP phri_http_request_duration_seconds Time to answer a request, by route.\n"
      << "# TYPE phri_http_request_duration_seconds histogram\n";
  const std::vector<double>& bounds = latency_buckets();
  for (const auto& [route, h] : latency_) {
    uint64_t cumulative = 0;
    for (size_t b = 0; b < h.counts.size(); ++b) {
      cumulative += h.counts[b];
      out << "phri_http_request_duration_seconds_bucket{route=\"" << label(route) << "\",le=\""
          << (b < bounds.size() ? number(bounds[b]) : std::string("+Inf")) << "\"} " << cumulative
          << "\n";
    }
    out << "phri_http_request_duration_seconds_sum{route=\"" << label(route) << "\"} "
        << number(h.sum) << "\n";
    out << "phri_http_request_duration_seconds_count{route=\"" << label(route) << "\"} " << h.total
        << "\n";
  }
  return out.str();
}

}  // namespace phri::server
