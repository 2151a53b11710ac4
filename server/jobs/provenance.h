// A job's provenance (docs/api.md#job-provenance): the phri binary that trained it (its version
// and the git commit CMake found when it configured the build), the executor and host, and
// what the training cost: threads, CPU seconds, the process's peak resident set and wall time,
// measured around train() by whatever trains the job. Its JSON is the same in the job resource
// and in a worker's report.
#pragma once

#include <chrono>
#include <nlohmann/json.hpp>
#include <string>

#include "phri/status.h"
#include "store/records.h"

namespace phri::server {

// This binary's version and commit and this machine's host name, with the executor given; the
// numbers are zero.
JobProvenance this_binary(const std::string& executor);

// The CPU time a TrainingMeter counts.
enum class CpuClock {
  kThread,   // the calling thread's: right when the job trains on that thread alone
  kProcess,  // every thread of the process: right when the process trains that job alone
};

// Wall and CPU time from construction to stop(). For one thread.
class TrainingMeter {
 public:
  explicit TrainingMeter(CpuClock clock);
  // this_binary(executor) with the threads given, the CPU and wall seconds since construction
  // and the process's peak resident set so far (getrusage's ru_maxrss).
  JobProvenance stop(const std::string& executor, int threads) const;

 private:
  CpuClock clock_;
  double cpu_start_;
  std::chrono::steady_clock::time_point wall_start_;
};

// {"version", "commit", "executor", "host", "threads", "cpu_seconds", "peak_rss_mb",
//  "train_wall_seconds"}
nlohmann::json to_json(const JobProvenance& provenance);
// The inverse; InvalidArgument naming the field (field + "." + key) for a value missing, of the
// wrong type or out of range, or a key it does not know.
Result<JobProvenance> provenance_from_json(const nlohmann::json& j, const std::string& field);

}  // namespace phri::server
