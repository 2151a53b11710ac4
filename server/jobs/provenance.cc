#include "jobs/provenance.h"

#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <utility>

// Set for this file alone by server/CMakeLists.txt (the root CMakeLists.txt finds it).
#ifndef PHRI_COMMIT
#define PHRI_COMMIT "unknown"
#endif

namespace phri::server {
namespace {

using nlohmann::json;

double cpu_seconds(CpuClock clock) {
  timespec t{};
  const clockid_t id =
      clock == CpuClock::kThread ? CLOCK_THREAD_CPUTIME_ID : CLOCK_PROCESS_CPUTIME_ID;
  if (::clock_gettime(id, &t) != 0) return 0;
  return static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_nsec) * 1e-9;
}

// ru_maxrss is in KiB on Linux.
double peak_rss_mb() {
  rusage u{};
  if (::getrusage(RUSAGE_SELF, &u) != 0) return 0;
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}

std::string host_name() {
  char name[256] = {0};
  if (::gethostname(name, sizeof name - 1) != 0 || name[0] == '\0') return "unknown";
  return name;
}

Status invalid(const std::string& field, const std::string& message) {
  return Status::InvalidArgument(field + ": " + message).with_field(field);
}

Status text_field(const json& j, const std::string& field, const char* key, std::string* out) {
  const std::string name = field + "." + key;
  if (!j.contains(key)) return invalid(name, "is missing");
  if (!j[key].is_string()) return invalid(name, "must be a string");
  *out = j[key].get<std::string>();
  if (out->empty() || out->size() > 256) return invalid(name, "must have 1 to 256 bytes");
  return Status::Ok();
}

Status non_negative_field(const json& j, const std::string& field, const char* key, double* out) {
  const std::string name = field + "." + key;
  if (!j.contains(key)) return invalid(name, "is missing");
  if (!j[key].is_number()) return invalid(name, "must be a number");
  *out = j[key].get<double>();
  if (!std::isfinite(*out) || *out < 0) return invalid(name, "must be a finite number ≥ 0");
  return Status::Ok();
}

}  // namespace

JobProvenance this_binary(const std::string& executor) {
  JobProvenance p;
  p.version = PHRI_VERSION;
  p.commit = PHRI_COMMIT;
  p.executor = executor;
  p.host = host_name();
  return p;
}

TrainingMeter::TrainingMeter(CpuClock clock)
    : clock_(clock),
      cpu_start_(cpu_seconds(clock)),
      wall_start_(std::chrono::steady_clock::now()) {}

JobProvenance TrainingMeter::stop(const std::string& executor, int threads) const {
  JobProvenance p = this_binary(executor);
  p.threads = threads;
  p.cpu_seconds = std::max(0.0, cpu_seconds(clock_) - cpu_start_);
  p.peak_rss_mb = peak_rss_mb();
  p.train_wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start_).count();
  return p;
}

json to_json(const JobProvenance& p) {
  return {{"version", p.version},         {"commit", p.commit},
          {"executor", p.executor},       {"host", p.host},
          {"threads", p.threads},         {"cpu_seconds", p.cpu_seconds},
          {"peak_rss_mb", p.peak_rss_mb}, {"train_wall_seconds", p.train_wall_seconds}};
}

Result<JobProvenance> provenance_from_json(const json& j, const std::string& field) {
  if (!j.is_object()) return invalid(field, "must be an object");
  const json known = to_json(JobProvenance{});
  for (const auto& [k, v] : j.items()) {
    if (!known.contains(k)) return invalid(field + "." + k, "is not a field");
  }
  JobProvenance p;
  const std::pair<const char*, std::string*> texts[] = {
      {"version", &p.version}, {"commit", &p.commit}, {"executor", &p.executor}, {"host", &p.host}};
  for (const auto& [key, out] : texts) {
    Status s = text_field(j, field, key, out);
    if (!s.ok()) return s;
  }
  if (p.executor != "local" && p.executor != "slurm") {
    return invalid(field + ".executor", "must be local or slurm");
  }
  if (!j.contains("threads")) return invalid(field + ".threads", "is missing");
  if (!j["threads"].is_number_integer() || j["threads"].get<int64_t>() < 1 ||
      j["threads"].get<int64_t>() > 4096) {
    return invalid(field + ".threads", "must be an integer in [1, 4096]");
  }
  p.threads = j["threads"].get<int>();
  const std::pair<const char*, double*> numbers[] = {{"cpu_seconds", &p.cpu_seconds},
                                                     {"peak_rss_mb", &p.peak_rss_mb},
                                                     {"train_wall_seconds", &p.train_wall_seconds}};
  for (const auto& [key, out] : numbers) {
    Status s = non_negative_field(j, field, key, out);
    if (!s.ok()) return s;
  }
  return p;
}

}  // namespace phri::server
