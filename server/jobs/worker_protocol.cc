#include "jobs/worker_protocol.h"

#include <string>

namespace phri::server {
namespace {

using nlohmann::json;

Status invalid(const std::string& field, const std::string& message) {
  return Status::InvalidArgument(field + ": " + message).with_field(field);
}

Result<LatentTrajectory> latent_from_json(const json& j, const std::string& field) {
  if (!j.is_object()) return invalid(field, "must be an object");
  for (const char* key : {"trajectory", "split", "labels", "states"}) {
    if (!j.contains(key)) return invalid(field + "." + key, "is missing");
  }
  LatentTrajectory l;
  if (!j["trajectory"].is_number_integer() || j["trajectory"].get<int64_t>() < 0) {
    return invalid(field + ".trajectory", "must be a non-negative integer");
  }
  l.trajectory = j["trajectory"].get<int>();
  if (!j["split"].is_string()) return invalid(field + ".split", "must be a string");
  l.split = j["split"].get<std::string>();
  if (!j["labels"].is_object()) return invalid(field + ".labels", "must be an object");
  for (const auto& [k, v] : j["labels"].items()) {
    if (!v.is_string()) return invalid(field + ".labels." + k, "must be a string");
    l.labels[k] = v.get<std::string>();
  }
  const json& rows = j["states"];
  if (!rows.is_array()) return invalid(field + ".states", "must be an array of rows");
  const size_t cols = rows.empty() || !rows[0].is_array() ? 0 : rows[0].size();
  l.states.resize(static_cast<Index>(rows.size()), static_cast<Index>(cols));
  for (size_t r = 0; r < rows.size(); ++r) {
    if (!rows[r].is_array() || rows[r].size() != cols) {
      return invalid(field + ".states", "rows must be arrays of one length");
    }
    for (size_t c = 0; c < cols; ++c) {
      if (!rows[r][c].is_number()) return invalid(field + ".states", "must hold numbers");
      l.states(static_cast<Index>(r), static_cast<Index>(c)) = rows[r][c].get<float>();
    }
  }
  return l;
}

}  // namespace

json epoch_report_json(const EpochRecord& record, double progress) {
  return {{"record", to_json(record)}, {"progress", progress}};
}

Result<EpochRecord> epoch_report_from_json(const json& j, double* progress) {
  if (!j.is_object()) return invalid("body", "must be an object");
  for (const auto& [k, v] : j.items()) {
    if (k != "record" && k != "progress") return invalid(k, "is not a known field");
  }
  if (!j.contains("progress") || !j["progress"].is_number()) {
    return invalid("progress", "must be a number");
  }
  *progress = j["progress"].get<double>();
  if (!(*progress >= 0 && *progress <= 1)) return invalid("progress", "must be in [0, 1]");
  if (!j.contains("record")) return invalid("record", "is missing");
  Result<EpochRecord> record = epoch_record_from_json(j["record"]);
  if (!record.ok()) return invalid("record", record.status().message());
  if (record->epoch < 1) return invalid("record.epoch", "must be at least 1");
  return record;
}

json result_json(const TrainOutcome& outcome) {
  json latents = json::array();
  for (const LatentTrajectory& l : outcome.latents) {
    json rows = json::array();
    for (Index r = 0; r < l.states.rows(); ++r) {
      json row = json::array();
      for (Index c = 0; c < l.states.cols(); ++c) row.push_back(l.states(r, c));
      rows.push_back(std::move(row));
    }
    latents.push_back({{"trajectory", l.trajectory},
                       {"split", l.split},
                       {"labels", l.labels},
                       {"states", std::move(rows)}});
  }
  return {{"test", to_json(outcome.test)},
          {"best_epoch", outcome.best_epoch},
          {"best_test", to_json(outcome.best_test)},
          {"latents", std::move(latents)}};
}

Result<TrainOutcome> result_from_json(const json& j) {
  if (!j.is_object()) return invalid("body", "must be an object");
  for (const auto& [k, v] : j.items()) {
    if (k != "test" && k != "latents" && k != "best_epoch" && k != "best_test") {
      return invalid(k, "is not a known field");
    }
  }
  if (!j.contains("test")) return invalid("test", "is missing");
  TrainOutcome out;
  Result<SplitMetrics> test = split_metrics_from_json(j["test"]);
  if (!test.ok()) return invalid("test", test.status().message());
  out.test = *test;
  // The best epoch and its test metrics come together or not at all (a result without them
  // keeps none).
  if (j.contains("best_epoch") != j.contains("best_test")) {
    return invalid(j.contains("best_epoch") ? "best_test" : "best_epoch",
                   "is missing (best_epoch and best_test come together)");
  }
  if (j.contains("best_epoch")) {
    if (!j["best_epoch"].is_number_integer() || j["best_epoch"].get<int64_t>() < 1 ||
        j["best_epoch"].get<int64_t>() > 100000) {
      return invalid("best_epoch", "must be an integer in [1, 100000]");
    }
    Result<SplitMetrics> best = split_metrics_from_json(j["best_test"]);
    if (!best.ok()) return invalid("best_test", best.status().message());
    out.best_epoch = j["best_epoch"].get<int>();
    out.best_test = *best;
  }
  if (!j.contains("latents") || !j["latents"].is_array()) {
    return invalid("latents", "must be an array");
  }
  for (size_t i = 0; i < j["latents"].size(); ++i) {
    Result<LatentTrajectory> l =
        latent_from_json(j["latents"][i], "latents[" + std::to_string(i) + "]");
    if (!l.ok()) return l.status();
    out.latents.push_back(std::move(*l));
  }
  return out;
}

}  // namespace phri::server
