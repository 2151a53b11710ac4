#include "phri/epoch_record.h"

#include <cmath>
#include <limits>

#include "phri/open_loop.h"

namespace phri {
namespace {

double json_number(const nlohmann::json& j) {
  return j.is_number() ? j.get<double>() : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace

std::vector<std::pair<std::string, double>> named_metrics(const SplitMetrics& m) {
  std::vector<std::pair<std::string, double>> out = {
      {"action_mse", m.action_mse}, {"obs_mse", m.obs_mse}, {"policy_mse", m.policy_mse}};
  for (const auto& [name, curve] : {std::pair{"rollout_obs_mse", &m.rollout_obs_mse},
                                    std::pair{"dyn_rollout_obs_mse", &m.dyn_rollout_obs_mse}}) {
    for (int k : kReportedHorizons) {
      out.emplace_back(std::string(name) + "_k" + std::to_string(k), at_horizon(*curve, k));
    }
  }
  return out;
}

nlohmann::json to_json(const SplitMetrics& m) {
  const auto curve = [](const std::vector<double>& v) {
    nlohmann::json out = nlohmann::json::array();
    for (double x : v) out.push_back(std::isfinite(x) ? nlohmann::json(x) : nlohmann::json());
    return out;
  };
  return {{"obs_mse", m.obs_mse},
          {"action_mse", m.action_mse},
          {"policy_mse", m.policy_mse},
          {"rollout_obs_mse", curve(m.rollout_obs_mse)},
          {"dyn_rollout_obs_mse", curve(m.dyn_rollout_obs_mse)}};
}

int best_epoch(const std::vector<EpochRecord>& epochs) {
  int best = 0;
  double lowest = 0;
  for (const EpochRecord& r : epochs) {
    if (!std::isfinite(r.val_loss)) continue;
    if (best == 0 || r.val_loss < lowest) {
      best = r.epoch;
      lowest = r.val_loss;
    }
  }
  return best;
}

nlohmann::json to_json(const EpochRecord& r) {
  return {{"epoch", r.epoch},
          {"loss", r.loss},
          {"val_loss", r.val_loss},
          {"val", to_json(r.val)},
          {"seconds", r.seconds}};
}

Result<SplitMetrics> split_metrics_from_json(const nlohmann::json& j) {
  if (!j.is_object()) return Status::InvalidArgument("metrics must be an object");
  for (const char* key : {"obs_mse", "action_mse", "policy_mse"}) {
    if (!j.contains(key) || !(j[key].is_number() || j[key].is_null())) {
      return Status::InvalidArgument(std::string("metrics need a number ") + key);
    }
  }
  SplitMetrics m;
  m.obs_mse = json_number(j["obs_mse"]);
  m.action_mse = json_number(j["action_mse"]);
  m.policy_mse = json_number(j["policy_mse"]);
  for (const auto& [key, out] : {std::pair{"rollout_obs_mse", &m.rollout_obs_mse},
                                 std::pair{"dyn_rollout_obs_mse", &m.dyn_rollout_obs_mse}}) {
    if (!j.contains(key)) continue;
    if (!j[key].is_array()) return Status::InvalidArgument(std::string(key) + " must be an array");
    for (const nlohmann::json& v : j[key]) {
      if (!(v.is_number() || v.is_null())) {
        return Status::InvalidArgument(std::string(key) + " must hold numbers");
      }
      out->push_back(json_number(v));
    }
  }
  return m;
}

Result<EpochRecord> epoch_record_from_json(const nlohmann::json& j) {
  if (!j.is_object() || !j.contains("epoch") || !j["epoch"].is_number_integer() ||
      !j.contains("loss") || !j.contains("val") || !j.contains("seconds")) {
    return Status::InvalidArgument("an epoch record needs epoch, loss, val and seconds");
  }
  Result<SplitMetrics> val = split_metrics_from_json(j["val"]);
  if (!val.ok()) return val.status();
  EpochRecord r;
  r.epoch = j["epoch"].get<int>();
  r.loss = json_number(j["loss"]);
  if (j.contains("val_loss")) r.val_loss = json_number(j["val_loss"]);
  r.val = *val;
  r.seconds = json_number(j["seconds"]);
  return r;
}

}  // namespace phri
