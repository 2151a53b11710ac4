// Analyses on demand: a sweep's table (SPEC §5), learning curves and separability, and the
// reservoir free response (SPEC §1).
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "api.h"
#include "http_reply.h"
#include "latent_separability.h"
#include "phri/free_response.h"
#include "phri/sweep_table.h"
#include "request_fields.h"
#include "sweep_curves.h"

namespace phri::server {

using nlohmann::json;

namespace {

// The sweep of the path's {id}, or a refusal.
Refusal find_sweep(Store& store, const Api::Params& p, SweepRecord* out) {
  int64_t id = 0;
  if (Refusal r = path_id(p[0], "sweep", &id)) return r;
  Result<SweepRecord> sweep = store.sweep(id);
  if (!sweep.ok()) return ApiError::from(sweep.status());
  *out = std::move(*sweep);
  return std::nullopt;
}

json number_or_null(double v) {
  return std::isfinite(v) ? json(v) : json(nullptr);
}

json to_json(const SampleSummary& s) {
  return {{"mean", number_or_null(s.mean)},
          {"median", number_or_null(s.median)},
          {"std", number_or_null(s.std)}};
}

json optional_number(const std::optional<double>& v) {
  return v ? number_or_null(*v) : json(nullptr);
}

// {shift, low, high}; an unbounded end (no 95% interval for so few values) is null.
json to_json(const std::optional<ShiftEstimate>& e) {
  if (!e) return nullptr;
  return {{"shift", number_or_null(e->shift)},
          {"low", number_or_null(e->low)},
          {"high", number_or_null(e->high)}};
}

// A metric's column of the table: its summary, p and shift against the reference.
json to_json(const MetricColumn& c) {
  json out = to_json(c.summary);
  out["p"] = optional_number(c.p);
  out["hl"] = to_json(c.shift);
  return out;
}

// Mean and sample standard deviation (n − 1) of what is there.
json mean_std(const std::vector<double>& v) {
  const SampleSummary s = summarize(v);
  return {{"mean", number_or_null(s.mean)}, {"std", number_or_null(s.std)}, {"n", s.n}};
}

}  // namespace

void Api::sweep_table(const httplib::Request& req, httplib::Response& res, const Params& p) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  SweepRecord sweep;
  if (Refusal r = find_sweep(store_, p, &sweep)) return write_error(res, *r);
  Result<std::vector<JobRecord>> jobs = store_.sweep_jobs(sweep.id);
  if (!jobs.ok()) return write_error(res, ApiError::from(jobs.status()));
  std::vector<JobResult> results;
  for (const JobRecord& j : *jobs) {
    if (j.state != JobState::kSucceeded || !j.test) continue;
    results.emplace_back(j.condition, static_cast<int64_t>(j.seed), j.test->action_mse,
                         j.test->obs_mse, j.test->policy_mse);
  }
  const SweepTable table =
      build_sweep_table(results, sweep.conditions, {"action_mse", "obs_mse", "policy_mse"});
  // The p-values of the one-step metrics also under their historical names.
  const std::vector<std::pair<const char*, const char*>> p_names = {
      {"p_action", "action_mse"}, {"p_obs", "obs_mse"}, {"p_policy", "policy_mse"}};
  json rows = json::array();
  for (const SweepTableRow& row : table.rows) {
    json r = {{"condition", row.condition}, {"n", row.n}};
    for (const std::string& metric : table.metrics) r[metric] = to_json(row.column(metric));
    for (const auto& [name, metric] : p_names) r[name] = optional_number(row.column(metric).p);
    rows.push_back(std::move(r));
  }
  json best = json::object();
  for (const std::string& metric : table.metrics) {
    const std::string& c = table.best_of(metric);
    best[metric] = c.empty() ? json(nullptr) : json(c);
  }
  write_json(res, 200,
             {{"sweep_id", sweep.id},
              {"reference", SweepTable::kReferenceCondition},
              {"metrics", table.metrics},
              {"rows", rows},
              {"best", best}});
}

void Api::sweep_curves(const httplib::Request& req, httplib::Response& res, const Params& p) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  SweepRecord sweep;
  if (Refusal r = find_sweep(store_, p, &sweep)) return write_error(res, *r);
  Result<std::vector<JobEpochs>> epochs = store_.sweep_epochs(sweep.id);
  if (!epochs.ok()) return write_error(res, ApiError::from(epochs.status()));
  json out = learning_curves(sweep.conditions, *epochs);
  out["sweep_id"] = sweep.id;
  write_json(res, 200, out);
}

void Api::sweep_separability(const httplib::Request& req, httplib::Response& res, const Params& p) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  SweepRecord sweep;
  if (Refusal r = find_sweep(store_, p, &sweep)) return write_error(res, *r);
  Result<std::vector<JobRecord>> jobs = store_.sweep_jobs(sweep.id);
  if (!jobs.ok()) return write_error(res, ApiError::from(jobs.status()));
  Result<std::map<int64_t, LatentSeparability>> known = store_.sweep_separability(sweep.id);
  if (!known.ok()) return write_error(res, ApiError::from(known.status()));
  // Jobs that succeeded before separability was recorded get it now, once.
  for (const JobRecord& j : *jobs) {
    if (j.state != JobState::kSucceeded || known->count(j.id)) continue;
    Result<std::vector<LatentTrajectory>> latents = store_.latents(j.id, std::nullopt);
    if (!latents.ok()) return write_error(res, ApiError::from(latents.status()));
    LatentSeparability s = score_latents(*latents);
    store_.record_separability(j.id, s);
    (*known)[j.id] = std::move(s);
  }
  json conditions = json::array();
  for (const std::string& condition : sweep.conditions) {
    std::vector<double> silhouettes;
    std::map<std::string, std::vector<double>> knn;
    int n = 0;
    for (const JobRecord& j : *jobs) {
      auto it = known->find(j.id);
      if (j.condition != condition || it == known->end()) continue;
      ++n;
      if (it->second.silhouette) silhouettes.push_back(*it->second.silhouette);
      for (const auto& [factor, accuracy] : it->second.knn) knn[factor].push_back(accuracy);
    }
    json knn_json = json::object();
    for (const auto& [factor, values] : knn) knn_json[factor] = mean_std(values);
    conditions.push_back({{"condition", condition},
                          {"n", n},
                          {"silhouette", mean_std(silhouettes)},
                          {"knn_accuracy", knn_json}});
  }
  write_json(res, 200, {{"sweep_id", sweep.id}, {"k", 5}, {"conditions", conditions}});
}

void Api::free_response(const httplib::Request& req, httplib::Response& res, const Params&) {
  if (Refusal r = check_query(req, {"kind", "n", "inputs", "seed", "sample"})) {
    return write_error(res, *r);
  }
  const std::string kind = req.has_param("kind") ? req.get_param_value("kind") : "crc";
  if (kind != "crc" && kind != "rc") {
    return write_error(res,
                       ApiError::bad_request("invalid_argument", "kind must be crc or rc", "kind"));
  }
  FreeResponseOptions o;
  o.complex = kind == "crc";
  int64_t n = 0, inputs = 0, seed = 0, sample = 0;
  if (Refusal r = query_integer(req, "n", 1000, 1, FreeResponse::kMaxNeurons, &n)) {
    return write_error(res, *r);
  }
  if (Refusal r = query_integer(req, "inputs", 3, 1, FreeResponse::kMaxInputs, &inputs)) {
    return write_error(res, *r);
  }
  if (Refusal r = query_integer(req, "seed", 0, 0, (int64_t{1} << 53) - 1, &seed)) {
    return write_error(res, *r);
  }
  if (Refusal r = query_integer(req, "sample", 32, 1, 256, &sample)) return write_error(res, *r);
  o.n = static_cast<int>(n);
  o.inputs = static_cast<int>(inputs);
  o.seed = static_cast<uint64_t>(seed);
  o.sample_neurons = static_cast<int>(sample);
  Result<FreeResponse> fr = phri::free_response(o);
  if (!fr.ok()) return write_error(res, ApiError::from(fr.status()));
  // traces [neuron][step], the dashboard's layout.
  json traces = json::array();
  for (Index k = 0; k < fr->traces.cols(); ++k) {
    json row = json::array();
    for (Index t = 0; t < fr->traces.rows(); ++t) row.push_back(fr->traces(t, k));
    traces.push_back(std::move(row));
  }
  write_json(res, 200,
             {{"kind", kind},
              {"n", o.n},
              {"inputs", o.inputs},
              {"seed", o.seed},
              {"input_steps", FreeResponse::kInputSteps},
              {"free_steps", FreeResponse::kFreeSteps},
              {"neurons", fr->neurons},
              {"traces", traces},
              {"frequencies", fr->frequencies},
              {"spectrum_input", fr->spectrum_input},
              {"spectrum_free", fr->spectrum_free},
              {"rms_input", fr->rms_input},
              {"rms_free", fr->rms_free},
              {"ratio", fr->ratio},
              {"dominant_frequencies", fr->dominant_frequencies}});
}

}  // namespace phri::server
