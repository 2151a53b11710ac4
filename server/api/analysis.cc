// Analyses on demand: a sweep's table (docs/metrics.md), learning curves and separability, and the
// reservoir free response (docs/model.md#reservoirs) and memory (docs/reservoir-memory.md).
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "analysis/grid_series.h"
#include "analysis/latent_separability.h"
#include "analysis/sweep_curves.h"
#include "api/api.h"
#include "api/request_fields.h"
#include "http/reply.h"
#include "phri/free_response.h"
#include "phri/open_loop.h"
#include "phri/phri_model.h"
#include "phri/reservoir_memory.h"
#include "phri/reservoir_modes.h"
#include "phri/rng.h"
#include "phri/rope_simulator.h"
#include "phri/sweep_table.h"
#include "phri/train_config.h"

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

// A proportion with its Wilson 95% interval: {accuracy, low, high, correct, trajectories};
// the numbers null without trajectories.
json trajectory_accuracy(int64_t correct, int64_t trajectories) {
  const std::optional<Proportion> w = wilson_interval(correct, trajectories);
  return {{"accuracy", w ? json(w->estimate) : json(nullptr)},
          {"low", w ? json(w->low) : json(nullptr)},
          {"high", w ? json(w->high) : json(nullptr)},
          {"correct", correct},
          {"trajectories", trajectories}};
}

// One job's separability: silhouette and, per factor, point and trajectory accuracy.
json job_separability(const JobRecord& job, const LatentSeparability& s) {
  json knn = json::object();
  for (const auto& [factor, score] : s.knn) {
    json f = trajectory_accuracy(score.correct, score.trajectories);
    f["point_accuracy"] = number_or_null(score.point_accuracy);
    knn[factor] = std::move(f);
  }
  return {{"job_id", job.id},
          {"seed", job.seed},
          {"silhouette", optional_number(s.silhouette)},
          {"knn", knn}};
}

// One condition's separability over its scored jobs: mean ± std over jobs of the silhouette
// and of the point and trajectory accuracies per factor; the trajectory accuracy also pooled
// over the jobs' trajectories with its Wilson interval; and each job's own numbers.
json separability_json(const std::string& condition, const std::vector<const JobRecord*>& jobs,
                       const std::map<int64_t, LatentSeparability>& known) {
  std::vector<double> silhouettes;
  std::map<std::string, std::vector<double>> points, trajectories;
  std::map<std::string, std::pair<int64_t, int64_t>> pooled;  // factor → (correct, total)
  json per_job = json::array();
  for (const JobRecord* j : jobs) {
    const LatentSeparability& s = known.at(j->id);
    if (s.silhouette) silhouettes.push_back(*s.silhouette);
    for (const auto& [factor, score] : s.knn) {
      points[factor].push_back(score.point_accuracy);
      if (score.trajectories > 0) {
        trajectories[factor].push_back(double(score.correct) / score.trajectories);
        pooled[factor].first += score.correct;
        pooled[factor].second += score.trajectories;
      }
    }
    per_job.push_back(job_separability(*j, s));
  }
  json knn = json::object(), by_trajectory = json::object();
  for (const auto& [factor, values] : points) knn[factor] = mean_std(values);
  for (const auto& [factor, values] : trajectories) {
    json f = mean_std(values);
    f.update(trajectory_accuracy(pooled[factor].first, pooled[factor].second));
    by_trajectory[factor] = std::move(f);
  }
  return {{"condition", condition},
          {"n", static_cast<int>(jobs.size())},
          {"silhouette", mean_std(silhouettes)},
          {"knn_accuracy", knn},
          {"knn_trajectory_accuracy", by_trajectory},
          {"jobs", per_job}};
}

// The test split's trivial predictors as rows under the model rows, with the columns they have
// a value for: persistence, linear, rank_k (observation and open loop), zero, ones (action).
json baseline_rows(const json& baselines, int state_dim) {
  const json& test = baselines["test"];
  const json& obs = test["obs_mse"];
  const json& act = test["action_mse"];
  const json& open = test["open_loop_obs_mse"];
  const auto open_loop = [&](json row, const char* name) {
    for (int k : kReportedHorizons) {
      const json& curve = open[name];
      const json v =
          curve.is_array() && static_cast<int>(curve.size()) >= k ? curve[k - 1] : json();
      row["rollout_obs_mse_k" + std::to_string(k)] = v;
      row["dyn_rollout_obs_mse_k" + std::to_string(k)] = v;
    }
    return row;
  };
  json rows = json::array();
  rows.push_back(
      open_loop({{"name", "persistence"}, {"obs_mse", obs["persistence"]}}, "persistence"));
  rows.push_back(open_loop({{"name", "linear"},
                            {"obs_mse", obs["linear"]},
                            {"action_mse", act["linear"]},
                            {"policy_mse", act["linear"]}},
                           "linear"));
  rows.push_back({{"name", "rank_k"}, {"state_dim", state_dim}, {"obs_mse", obs["rank_k"]}});
  rows.push_back({{"name", "zero"}, {"action_mse", act["zero"]}, {"policy_mse", act["zero"]}});
  rows.push_back({{"name", "ones"}, {"action_mse", act["ones"]}, {"policy_mse", act["ones"]}});
  return {{"split", "test"}, {"state_dim", state_dim}, {"rows", rows}};
}

}  // namespace

namespace {

// A table row's JSON: condition, grid point, n, each metric's column and the historical p names.
json table_row(const SweepTableRow& row, const json& grid,
               const std::vector<std::string>& metrics) {
  // The p-values of the one-step metrics also under their historical names.
  const std::vector<std::pair<const char*, const char*>> p_names = {
      {"p_action", "action_mse"}, {"p_obs", "obs_mse"}, {"p_policy", "policy_mse"}};
  json r = {{"condition", row.condition}, {"grid", grid}, {"n", row.n}};
  for (const std::string& metric : metrics) r[metric] = to_json(row.column(metric));
  for (const auto& [name, metric] : p_names) r[name] = optional_number(row.column(metric).p);
  return r;
}

// The row with the lowest finite mean of the metric (the first on a tie); nullptr when none.
const json* best_row(const json& rows, const std::string& metric) {
  const json* best = nullptr;
  for (const json& r : rows) {
    const json& mean = r[metric]["mean"];
    if (mean.is_number() && (best == nullptr || mean.get<double>() < (*best)[metric]["mean"])) {
      best = &r;
    }
  }
  return best;
}

}  // namespace

json Api::table_baselines(const SweepRecord& sweep) {
  const int state_dim = sweep.config.value("state_dim", 3);
  Result<json> baselines = datasets_.baselines(sweep.dataset_id, state_dim);
  if (!baselines.ok()) return nullptr;
  json out = baseline_rows(*baselines, state_dim);
  if (!sweep.grid.contains("state_dim")) return out;
  for (const json& k : sweep.grid["state_dim"]) {
    if (!k.is_number_integer() || k.get<int>() == state_dim) continue;
    Result<json> other = datasets_.baselines(sweep.dataset_id, k.get<int>());
    if (!other.ok()) continue;
    out["rows"].push_back(
        {{"name", "rank_k"}, {"state_dim", k}, {"obs_mse", (*other)["test"]["obs_mse"]["rank_k"]}});
  }
  return out;
}

Result<std::vector<JobRecord>> Api::sweep_results(int64_t sweep_id, CheckpointChoice which) {
  Result<std::vector<JobRecord>> jobs = store_.sweep_jobs(sweep_id);
  if (!jobs.ok() || which == CheckpointChoice::kLast) return jobs;
  for (JobRecord& j : *jobs) j.test = j.best_test;
  return jobs;
}

Result<json> Api::table_json(const SweepRecord& sweep, CheckpointChoice which) {
  Result<std::vector<JobRecord>> jobs = sweep_results(sweep.id, which);
  if (!jobs.ok()) return jobs.status();
  std::vector<std::string> names;
  for (const auto& [name, value] : named_metrics(SplitMetrics{})) names.push_back(name);
  // One table per grid point: p and shift compare against the reference at the same point.
  const std::vector<json> points = grid_points(sweep.grid);
  std::vector<SweepTable> tables;
  for (const json& point : points) {
    std::vector<JobResult> results;
    for (const JobRecord& j : *jobs) {
      if (j.state != JobState::kSucceeded || !j.test || j.grid != point) continue;
      std::map<std::string, double> values;
      for (const auto& [name, value] : named_metrics(*j.test)) values[name] = value;
      results.emplace_back(j.condition, static_cast<int64_t>(j.seed), std::move(values));
    }
    tables.push_back(build_sweep_table(results, sweep.conditions, names));
  }
  const std::vector<std::string>& metrics = tables.front().metrics;
  json rows = json::array();
  for (const std::string& condition : sweep.conditions) {
    for (size_t i = 0; i < points.size(); ++i) {
      for (const SweepTableRow& row : tables[i].rows) {
        if (row.condition == condition) rows.push_back(table_row(row, points[i], metrics));
      }
    }
  }
  // Best: the row with the lowest mean; for a grid sweep also its grid point.
  json best = json::object(), best_grid = json::object();
  for (const std::string& metric : metrics) {
    const json* b = best_row(rows, metric);
    best[metric] = b ? (*b)["condition"] : json(nullptr);
    best_grid[metric] = b ? (*b)["grid"] : json(nullptr);
  }
  json out = {{"sweep_id", sweep.id},
              {"reference", SweepTable::kReferenceCondition},
              {"grid", sweep.grid},
              {"metrics", metrics},
              {"rows", rows},
              {"best", best},
              {"baselines", table_baselines(sweep)}};
  if (!sweep.grid.empty()) out["best_grid"] = best_grid;
  return out;
}

void Api::sweep_table(const httplib::Request& req, httplib::Response& res, const Params& p) {
  if (Refusal r = check_query(req, {"checkpoint"})) return write_error(res, *r);
  CheckpointChoice which;
  if (Refusal r = checkpoint_choice(req, &which)) return write_error(res, *r);
  SweepRecord sweep;
  if (Refusal r = find_sweep(store_, p, &sweep)) return write_error(res, *r);
  Result<json> table = table_json(sweep, which);
  if (!table.ok()) return write_error(res, ApiError::from(table.status()));
  write_json(res, 200, *table);
}

void Api::sweep_curves(const httplib::Request& req, httplib::Response& res, const Params& p) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  SweepRecord sweep;
  if (Refusal r = find_sweep(store_, p, &sweep)) return write_error(res, *r);
  Result<std::vector<JobEpochs>> epochs = store_.sweep_epochs(sweep.id);
  if (!epochs.ok()) return write_error(res, ApiError::from(epochs.status()));
  json out = learning_curves(sweep_series(sweep), *epochs);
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
  // Jobs that succeeded before separability was recorded, or whose record predates the
  // per-trajectory vote, get it now, once.
  for (const JobRecord& j : *jobs) {
    if (j.state != JobState::kSucceeded) continue;
    auto it = known->find(j.id);
    if (it != known->end() && it->second.current) continue;
    Result<std::vector<LatentTrajectory>> latents = store_.latents(j.id, std::nullopt);
    if (!latents.ok()) return write_error(res, ApiError::from(latents.status()));
    LatentSeparability s = score_latents(*latents);
    store_.record_separability(j.id, s);
    (*known)[j.id] = std::move(s);
  }
  json conditions = json::array();
  for (const Series& row : sweep_series(sweep)) {
    std::vector<const JobRecord*> scored;
    for (const JobRecord& j : *jobs) {
      if (in_series(row, j.condition, j.grid) && known->count(j.id)) scored.push_back(&j);
    }
    json entry = separability_json(row.condition, scored, *known);
    entry["grid"] = row.grid;
    conditions.push_back(std::move(entry));
  }
  write_json(res, 200, {{"sweep_id", sweep.id}, {"k", 5}, {"conditions", conditions}});
}

namespace {

// kind, n, inputs, seed and the reservoir knobs (rc_radius, rc_leak, rc_phase, checked as the
// config keys are) of a reservoir the analysis routes draw; n at most max_n.
Refusal read_reservoir_query(const httplib::Request& req, FreeResponseOptions* o,
                             int64_t max_n = FreeResponse::kMaxNeurons) {
  const std::string kind = req.has_param("kind") ? req.get_param_value("kind") : "crc";
  if (kind != "crc" && kind != "rc") {
    return ApiError::bad_request("invalid_argument", "kind must be crc or rc", "kind");
  }
  o->complex = kind == "crc";
  int64_t n = 0, inputs = 0, seed = 0;
  if (Refusal r = query_integer(req, "n", std::min<int64_t>(1000, max_n), 1, max_n, &n)) return r;
  if (Refusal r = query_integer(req, "inputs", 3, 1, FreeResponse::kMaxInputs, &inputs)) return r;
  if (Refusal r = query_integer(req, "seed", 0, 0, (int64_t{1} << 53) - 1, &seed)) return r;
  o->n = static_cast<int>(n);
  o->inputs = static_cast<int>(inputs);
  o->seed = static_cast<uint64_t>(seed);
  TrainConfig knobs;
  for (const char* key : {"rc_radius", "rc_leak", "rc_phase"}) {
    if (!req.has_param(key)) continue;
    Status s = apply_override(knobs, std::string(key) + "=" + req.get_param_value(key));
    if (!s.ok()) return ApiError::from(s);
  }
  o->knobs = model_shape(knobs, 1, 1).knobs;
  return std::nullopt;
}

json knobs_json(const ReservoirKnobs& k) {
  return {{"rc_radius", k.radius}, {"rc_leak", k.leak}, {"rc_phase", k.phase}};
}

json histogram_json(const Histogram& h) {
  return {{"edges", h.edges}, {"counts", h.counts}};
}

}  // namespace

void Api::reservoir_frequencies(const httplib::Request& req, httplib::Response& res,
                                const Params&) {
  if (Refusal r = check_query(
          req, {"kind", "n", "inputs", "seed", "rc_radius", "rc_leak", "rc_phase", "dt", "bins"})) {
    return write_error(res, *r);
  }
  FreeResponseOptions o;
  if (Refusal r = read_reservoir_query(req, &o)) return write_error(res, *r);
  int64_t bins = 0;
  if (Refusal r = query_integer(req, "bins", 60, 1, 1000, &bins)) return write_error(res, *r);
  double dt = 1.0 / 30.0;
  if (req.has_param("dt")) {
    char* end = nullptr;
    const std::string text = req.get_param_value("dt");
    dt = std::strtod(text.c_str(), &end);
    if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(dt) || dt <= 0 ||
        dt > 10) {
      return write_error(res, ApiError::bad_request(
                                  "out_of_range", "dt must be a number in (0, 10] seconds", "dt"));
    }
  }
  Rng rng(o.seed);
  const Reservoir reservoir = Reservoir::create(o.n, o.inputs, o.complex, rng, false, o.knobs);
  NeuronModes modes = neuron_modes(reservoir);
  std::vector<double> hz;
  for (double f : modes.frequency) hz.push_back(f / dt);
  write_json(res, 200,
             {{"kind", o.complex ? "crc" : "rc"},
              {"n", o.n},
              {"inputs", o.inputs},
              {"seed", o.seed},
              {"knobs", knobs_json(o.knobs)},
              {"dt", dt},
              {"frequency_hz", histogram_json(histogram(hz, 0, 0.5 / dt, static_cast<int>(bins)))},
              {"decay", histogram_json(histogram(modes.decay, 0, 1, static_cast<int>(bins)))},
              {"neurons", {{"frequency_hz", hz}, {"decay", modes.decay}}}});
}

void Api::free_response(const httplib::Request& req, httplib::Response& res, const Params&) {
  if (Refusal r = check_query(
          req, {"kind", "n", "inputs", "seed", "sample", "rc_radius", "rc_leak", "rc_phase"})) {
    return write_error(res, *r);
  }
  FreeResponseOptions o;
  if (Refusal r = read_reservoir_query(req, &o)) return write_error(res, *r);
  const std::string kind = o.complex ? "crc" : "rc";
  int64_t sample = 0;
  if (Refusal r = query_integer(req, "sample", 32, 1, 256, &sample)) return write_error(res, *r);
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
              {"knobs", knobs_json(o.knobs)},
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

void Api::reservoir_memory(const httplib::Request& req, httplib::Response& res, const Params&) {
  if (Refusal r = check_query(req, {"kind", "n", "seed", "rc_radius", "rc_leak", "rc_phase"})) {
    return write_error(res, *r);
  }
  FreeResponseOptions fo;
  if (Refusal r = read_reservoir_query(req, &fo, MemoryProtocol::kMaxNeurons)) {
    return write_error(res, *r);
  }
  ReservoirMemoryOptions o;
  o.n = fo.n;
  o.complex = fo.complex;
  o.seed = fo.seed;
  o.knobs = fo.knobs;
  Result<ReservoirMemory> m = phri::reservoir_memory(o);
  if (!m.ok()) return write_error(res, ApiError::from(m.status()));
  using MP = MemoryProtocol;
  write_json(res, 200,
             {{"kind", o.complex ? "crc" : "rc"},
              {"n", o.n},
              {"seed", o.seed},
              {"knobs", knobs_json(o.knobs)},
              {"protocol",
               {{"input_scale", MP::kInputScale},
                {"washout", MP::kWashout},
                {"train_steps", MP::kTrainSteps},
                {"test_steps", MP::kTestSteps},
                {"max_delay", MP::kMaxDelay},
                {"ridge", MP::kRidge},
                {"echo_steps", MP::kEchoSteps},
                {"echo_threshold", MP::kEchoThreshold}}},
              {"memory_capacity", m->memory.capacity},
              {"r2", m->memory.r2},
              {"echo",
               {{"distance", m->echo.distance},
                {"steps", m->echo.steps ? json(*m->echo.steps) : json(nullptr)}}},
              {"linear_radius", m->linear_radius}});
}

// The dominant frequency of the active wrist per trajectory (the peak of its y-z spectrum),
// summarized per (motion, speed): what the reservoirs' natural frequencies should cover.
void Api::dataset_frequencies(const httplib::Request& req, httplib::Response& res,
                              const Params& p) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  int64_t id = 0;
  if (Refusal r = path_id(p[0], "dataset", &id)) return write_error(res, *r);
  Result<std::shared_ptr<const DatasetIndex>> d = datasets_.index(id);
  if (!d.ok()) return write_error(res, ApiError::from(d.status()));
  const Dataset& header = (*d)->header;
  if (header.obs_dim != 60) {
    return write_error(res, ApiError::conflict("dataset " + std::to_string(id) +
                                                   " has no 60-column skeleton observations "
                                                   "to find the active wrist in",
                                               "id"));
  }
  std::map<std::pair<std::string, std::string>, std::vector<double>> groups;
  for (size_t i = 0; i < header.trajectories.size(); ++i) {
    const auto& labels = header.trajectories[i].labels;
    auto arm = labels.find("arm");
    if (arm == labels.end() || (arm->second != "left" && arm->second != "right")) continue;
    Result<Trajectory> t = datasets_.trajectory(id, **d, i);
    if (!t.ok()) return write_error(res, ApiError::from(t.status()));
    const WristStats w =
        active_wrist_stats(t->obs, arm->second == "left" ? Arm::kLeft : Arm::kRight, header.dt);
    if (w.period <= 0) continue;
    const auto label = [&](const char* key) {
      auto it = labels.find(key);
      return it == labels.end() ? std::string() : it->second;
    };
    groups[{label("motion"), label("speed")}].push_back(1.0 / w.period);
  }
  json out = json::array();
  for (const auto& [key, hz] : groups) {
    const SampleSummary s = summarize(hz);
    out.push_back({{"motion", key.first},
                   {"speed", key.second},
                   {"trajectories", s.n},
                   {"frequency_hz",
                    {{"mean", s.mean},
                     {"std", s.std},
                     {"min", *std::min_element(hz.begin(), hz.end())},
                     {"max", *std::max_element(hz.begin(), hz.end())}}}});
  }
  write_json(res, 200, {{"dataset_id", id}, {"dt", header.dt}, {"groups", out}});
}

}  // namespace phri::server
