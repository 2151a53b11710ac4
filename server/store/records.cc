#include "store/records.h"

namespace phri::server {

using nlohmann::json;

const char* to_string(JobState state) {
  switch (state) {
    case JobState::kQueued:
      return "queued";
    case JobState::kRunning:
      return "running";
    case JobState::kSucceeded:
      return "succeeded";
    case JobState::kFailed:
      return "failed";
    case JobState::kCancelled:
      return "cancelled";
  }
  return "queued";
}

std::optional<JobState> parse_job_state(const std::string& text) {
  for (JobState s : {JobState::kQueued, JobState::kRunning, JobState::kSucceeded, JobState::kFailed,
                     JobState::kCancelled}) {
    if (text == to_string(s)) return s;
  }
  return std::nullopt;
}

bool is_final(JobState state) {
  return state == JobState::kSucceeded || state == JobState::kFailed ||
         state == JobState::kCancelled;
}

json knn_to_json(const std::map<std::string, KnnScore>& knn) {
  json out = json::object();
  for (const auto& [key, s] : knn) {
    out[key] = {{"point_accuracy", s.point_accuracy},
                {"trajectories", s.trajectories},
                {"correct", s.correct}};
  }
  return out;
}

std::map<std::string, KnnScore> knn_from_json(const json& knn, bool* current) {
  std::map<std::string, KnnScore> out;
  if (!knn.is_object()) return out;
  for (auto it = knn.begin(); it != knn.end(); ++it) {
    const json& v = it.value();
    if (v.is_number()) {
      out[it.key()].point_accuracy = v.get<double>();
      *current = false;
    } else if (v.is_object() && v.value("point_accuracy", json()).is_number() &&
               v.value("trajectories", json()).is_number_integer() &&
               v.value("correct", json()).is_number_integer()) {
      out[it.key()] = {v["point_accuracy"].get<double>(), v["trajectories"].get<int>(),
                       v["correct"].get<int>()};
    }
  }
  return out;
}

}  // namespace phri::server
