#include "analysis/sweep_curves.h"

#include "phri/open_loop.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>

namespace phri::server {

using nlohmann::json;

namespace {

// Mean and sample standard deviation, in double.
std::pair<double, double> mean_std(const std::vector<double>& v) {
  double mean = 0;
  for (double x : v) mean += x;
  mean /= static_cast<double>(v.size());
  double ss = 0;
  for (double x : v) ss += (x - mean) * (x - mean);
  const double std = v.size() > 1 ? std::sqrt(ss / static_cast<double>(v.size() - 1)) : 0.0;
  return {mean, std};
}

}  // namespace

json learning_curves(const std::vector<Series>& series, const std::vector<JobEpochs>& jobs) {
  using Metric = std::function<double(const EpochRecord&)>;
  const std::vector<std::pair<const char*, Metric>> metrics = {
      {"loss", [](const EpochRecord& e) { return e.loss; }},
      {"action_mse", [](const EpochRecord& e) { return e.val.action_mse; }},
      {"obs_mse", [](const EpochRecord& e) { return e.val.obs_mse; }},
      {"policy_mse", [](const EpochRecord& e) { return e.val.policy_mse; }},
      {"rollout_obs_mse_k10",
       [](const EpochRecord& e) { return at_horizon(e.val.rollout_obs_mse, 10); }},
      {"rollout_obs_mse_k30",
       [](const EpochRecord& e) { return at_horizon(e.val.rollout_obs_mse, 30); }},
      {"dyn_rollout_obs_mse_k10",
       [](const EpochRecord& e) { return at_horizon(e.val.dyn_rollout_obs_mse, 10); }},
      {"dyn_rollout_obs_mse_k30",
       [](const EpochRecord& e) { return at_horizon(e.val.dyn_rollout_obs_mse, 30); }}};
  json out = json::array();
  for (const Series& row : series) {
    std::map<int, std::vector<const EpochRecord*>> by_epoch;
    for (const JobEpochs& job : jobs) {
      if (!in_series(row, job.condition, job.grid)) continue;
      for (const EpochRecord& e : job.epochs) by_epoch[e.epoch].push_back(&e);
    }
    json entry = {{"condition", row.condition},
                  {"grid", row.grid},
                  {"epochs", json::array()},
                  {"n", json::array()}};
    for (const auto& [name, metric] : metrics) {
      entry[name] = {{"mean", json::array()}, {"std", json::array()}};
    }
    for (const auto& [epoch, records] : by_epoch) {
      entry["epochs"].push_back(epoch);
      entry["n"].push_back(records.size());
      for (const auto& [name, metric] : metrics) {
        std::vector<double> values;
        for (const EpochRecord* e : records) values.push_back(metric(*e));
        const auto [mean, std] = mean_std(values);
        entry[name]["mean"].push_back(mean);
        entry[name]["std"].push_back(std);
      }
    }
    out.push_back(std::move(entry));
  }
  return {{"conditions", out}};
}

json open_loop_curves(const std::vector<Series>& series, const std::vector<JobRecord>& jobs) {
  size_t horizon = 0;
  for (const JobRecord& j : jobs) {
    if (j.state == JobState::kSucceeded && j.test) {
      horizon =
          std::max({horizon, j.test->rollout_obs_mse.size(), j.test->dyn_rollout_obs_mse.size()});
    }
  }
  json out = json::array();
  for (const Series& row : series) {
    std::vector<const SplitMetrics*> tests;
    for (const JobRecord& j : jobs) {
      if (in_series(row, j.condition, j.grid) && j.state == JobState::kSucceeded && j.test) {
        tests.push_back(&*j.test);
      }
    }
    json entry = {{"condition", row.condition}, {"grid", row.grid}, {"n", tests.size()}};
    for (const auto& [name, curve] :
         {std::pair{"rollout_obs_mse", &SplitMetrics::rollout_obs_mse},
          std::pair{"dyn_rollout_obs_mse", &SplitMetrics::dyn_rollout_obs_mse}}) {
      json mean = json::array(), std = json::array();
      for (size_t k = 1; k <= horizon && !tests.empty(); ++k) {
        std::vector<double> values;
        for (const SplitMetrics* t : tests)
          values.push_back(at_horizon(t->*curve, static_cast<int>(k)));
        const auto [m, s] = mean_std(values);
        mean.push_back(m);
        std.push_back(s);
      }
      entry[name] = {{"mean", mean}, {"std", std}};
    }
    out.push_back(std::move(entry));
  }
  return {{"horizon", horizon}, {"conditions", out}};
}

}  // namespace phri::server
