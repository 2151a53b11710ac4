// /api/v1/sweeps: create (a job per condition × grid point × seed; idempotent with
// Idempotency-Key), list, read, name/notes/tags, delete, cancel, open-loop curves.
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <set>

#include "analysis/grid_series.h"
#include "analysis/sweep_curves.h"
#include "api/annotation.h"
#include "api/api.h"
#include "api/json_shapes.h"
#include "api/request_fields.h"
#include "http/reply.h"
#include "jobs/job_files.h"
#include "phri/train_config.h"
#include "store/clock.h"

namespace phri::server {
namespace {

using nlohmann::json;

constexpr size_t kMaxName = 100;
constexpr int64_t kMaxSeeds = 1000;
constexpr int64_t kMaxSeed = (int64_t{1} << 53) - 1;  // exact in a JSON number

Refusal read_conditions(const json* value, std::vector<std::string>* out) {
  if (value == nullptr) {
    *out = all_conditions();
    return std::nullopt;
  }
  if (!value->is_array() || value->empty() || value->size() > 8) {
    return ApiError::bad_request("wrong_type",
                                 "conditions must be an array of 1 to 8 flags such as \"+D+A+C\"",
                                 "conditions");
  }
  std::set<std::string> seen;
  for (size_t i = 0; i < value->size(); ++i) {
    const std::string field = "conditions[" + std::to_string(i) + "]";
    std::string text;
    if (Refusal r = json_string((*value)[i], field, 1, 32, &text)) return r;
    Result<Flags> flags = parse_flags(text);
    if (!flags.ok()) {
      return ApiError::bad_request("invalid_argument", flags.status().message(), field);
    }
    const std::string canonical = to_string(*flags);
    if (!seen.insert(canonical).second) {
      return ApiError::bad_request("invalid_argument",
                                   "condition " + canonical + " is listed twice", field);
    }
    out->push_back(canonical);
  }
  return std::nullopt;
}

Refusal read_seeds(const json* seeds, const json* num_seeds, const std::string& preset,
                   std::vector<uint64_t>* out) {
  if (seeds != nullptr && num_seeds != nullptr) {
    return ApiError::bad_request("invalid_argument", "give seeds or num_seeds, not both",
                                 "num_seeds");
  }
  if (seeds != nullptr) {
    if (!seeds->is_array() || seeds->empty() || static_cast<int64_t>(seeds->size()) > kMaxSeeds) {
      return ApiError::bad_request(
          "wrong_type", "seeds must be an array of 1 to " + std::to_string(kMaxSeeds) + " integers",
          "seeds");
    }
    std::set<uint64_t> seen;
    for (size_t i = 0; i < seeds->size(); ++i) {
      const std::string field = "seeds[" + std::to_string(i) + "]";
      int64_t seed = 0;
      if (Refusal r = json_integer((*seeds)[i], field, 0, kMaxSeed, &seed)) return r;
      if (!seen.insert(static_cast<uint64_t>(seed)).second) {
        return ApiError::bad_request("invalid_argument",
                                     "seed " + std::to_string(seed) + " is listed twice", field);
      }
      out->push_back(static_cast<uint64_t>(seed));
    }
    return std::nullopt;
  }
  int64_t n = preset_num_seeds(preset);
  if (num_seeds != nullptr) {
    if (Refusal r = json_integer(*num_seeds, "num_seeds", 1, kMaxSeeds, &n)) return r;
  }
  for (int64_t s = 0; s < n; ++s) out->push_back(static_cast<uint64_t>(s));
  return std::nullopt;
}

constexpr size_t kMaxJobs = 1000;  // a grid sweep's conditions × grid points × seeds

// A config error of apply_json (field "config.<key>") as a refusal naming `field` instead.
ApiError config_error(const Status& s, const std::string& field) {
  ApiError e = ApiError::from(s);
  if (s.message().rfind("unknown config key", 0) == 0) e.code = "unknown_field";
  e.field = field;
  return e;
}

// "grid": {"<config key>": [values…], …} over `config` (the preset with the overrides): each
// value checked as a config override and kept as the config holds it (so 20.0 for an integer
// key is 20); a key also in the overrides, an empty list or a value listed twice is refused.
Refusal read_grid(const json& grid, const TrainConfig& config, const json& overrides, json* out) {
  if (!grid.is_object()) {
    return ApiError::bad_request(
        "wrong_type", "grid must be an object of config keys, each with a list of values", "grid");
  }
  *out = json::object();
  for (auto it = grid.begin(); it != grid.end(); ++it) {
    const std::string field = "grid." + it.key();
    if (overrides.contains(it.key())) {
      return ApiError::bad_request("invalid_argument",
                                   it.key() + " is in both config and grid: give it in one", field);
    }
    if (!it.value().is_array() || it.value().empty()) {
      return ApiError::bad_request("wrong_type", field + " must be a non-empty list of values",
                                   field);
    }
    json values = json::array();
    for (size_t i = 0; i < it.value().size(); ++i) {
      const std::string item = field + "[" + std::to_string(i) + "]";
      TrainConfig point = config;
      Status s = apply_json(point, json{{it.key(), it.value()[i]}});
      if (!s.ok()) {
        return config_error(s, s.message().rfind("unknown config key", 0) == 0 ? field : item);
      }
      const json value = to_json(point)[it.key()];
      if (std::find(values.begin(), values.end(), value) != values.end()) {
        return ApiError::bad_request("invalid_argument",
                                     it.key() + " " + value.dump() + " is listed twice", item);
      }
      values.push_back(value);
    }
    (*out)[it.key()] = values;
  }
  return std::nullopt;
}

// At most kMaxJobs jobs in a grid sweep, counted without listing its points (a grid of many
// keys can have more points than memory holds).
Refusal check_job_count(const NewSweep& sweep) {
  if (sweep.grid.empty()) return std::nullopt;
  double points = 1;  // exact up to 2^53, far beyond the limit
  for (const json& values : sweep.grid) points *= static_cast<double>(values.size());
  const double jobs = points * static_cast<double>(sweep.conditions.size() * sweep.seeds.size());
  if (jobs <= static_cast<double>(kMaxJobs)) return std::nullopt;
  char count[32];
  std::snprintf(count, sizeof count, "%.0f", jobs);
  char point_count[32];
  std::snprintf(point_count, sizeof point_count, "%.0f", points);
  return ApiError::bad_request(
      "out_of_range",
      "a grid sweep has at most " + std::to_string(kMaxJobs) + " jobs; this one has " + count +
          " (" + std::to_string(sweep.conditions.size()) + " conditions × " + point_count +
          " grid points × " + std::to_string(sweep.seeds.size()) + " seeds)",
      "grid");
}

// The body of POST /sweeps as a NewSweep (without the idempotency fields).
Refusal read_sweep(const json& body, NewSweep* out) {
  JsonFields f(body);
  out->name = "sweep";
  std::string name;
  if (Refusal r = f.string("name", 0, kMaxName, &name)) return r;
  if (!name.empty()) out->name = name;
  if (Refusal r = f.integer("dataset_id", 1, INT64_MAX, &out->dataset_id, true)) return r;
  out->preset = "quick";
  if (Refusal r = f.string("preset", 1, 32, &out->preset)) return r;
  Result<TrainConfig> config = preset_config(out->preset);
  if (!config.ok()) return ApiError::from(config.status());
  if (Refusal r = read_conditions(f.take("conditions"), &out->conditions)) return r;
  const json* seeds = f.take("seeds");
  const json* num_seeds = f.take("num_seeds");
  if (Refusal r = read_seeds(seeds, num_seeds, out->preset, &out->seeds)) return r;
  out->overrides = json::object();
  if (const json* overrides = f.take("config")) {
    Status s = apply_json(*config, *overrides);
    if (!s.ok()) return config_error(s, s.field());
    out->overrides = *overrides;
  }
  if (const json* grid = f.take("grid")) {
    if (Refusal r = read_grid(*grid, *config, out->overrides, &out->grid)) return r;
  }
  if (Refusal r = f.finish()) return r;
  if (Refusal r = check_job_count(*out)) return r;
  out->points = grid_points(out->grid);
  out->config = to_json(*config);
  return std::nullopt;
}

}  // namespace

void Api::patch_sweep(const httplib::Request& req, httplib::Response& res, const Params& p) {
  int64_t id = 0;
  Annotation a;
  if (Refusal r = read_patch(req, p[0], "sweep", &id, &a)) return write_error(res, *r);
  Status s = store_.update_sweep(id, a.name, a.notes, a.tags);
  if (!s.ok()) return write_error(res, ApiError::from(s));
  get_sweep(req, res, p);
}

void Api::delete_sweep(const httplib::Request& req, httplib::Response& res, const Params& p) {
  int64_t id = 0;
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  if (Refusal r = path_id(p[0], "sweep", &id)) return write_error(res, *r);
  Result<std::vector<int64_t>> jobs = store_.delete_sweep(id);
  if (!jobs.ok()) {
    ApiError e = ApiError::from(jobs.status());
    if (jobs.status().code() == Status::Code::kFailedPrecondition)
      e = ApiError::conflict(jobs.status().message(), "id");
    return write_error(res, e);
  }
  // The rows are gone; their folders go after the commit (a crash in between leaves orphans
  // that the next start removes).
  for (int64_t job : *jobs) {
    std::error_code ec;
    std::filesystem::remove_all(job_folder(options_.data_dir, job), ec);
  }
  write_json(res, 200, {{"deleted", {{"sweep", id}, {"jobs", jobs->size()}}}});
}

void Api::create_sweep(const httplib::Request& req, httplib::Response& res, const Params&) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  json body;
  if (Refusal r = parse_json_object(req.body, &body)) return write_error(res, *r);
  NewSweep sweep;
  if (Refusal r = read_sweep(body, &sweep)) return write_error(res, *r);
  IdempotencyKey key;
  if (Refusal r = read_idempotency_key(req, body.dump(), &key)) return write_error(res, *r);
  sweep.idempotency_key = key.key;
  sweep.request_hash = key.request_hash;
  sweep.created_at = unix_now();
  Result<CreatedSweep> created = store_.create_sweep(sweep);
  if (!created.ok()) return write_error(res, ApiError::from(created.status()));
  if (!created->replayed) executor_.notify();
  if (created->replayed) res.set_header("Idempotent-Replayed", "true");
  res.set_header("Location", "/api/v1/sweeps/" + std::to_string(created->sweep.id));
  write_json(res, 201, to_json(created->sweep, unix_now(), &created->jobs));
}

void Api::list_sweeps(const httplib::Request& req, httplib::Response& res, const Params&) {
  if (Refusal r = check_query(req, {"state", "limit", "offset", "tag", "order"})) {
    return write_error(res, *r);
  }
  Page page;
  if (Refusal r = query_page(req, &page)) return write_error(res, *r);
  std::optional<std::string> tag;
  bool descending = false;
  if (Refusal r = read_list_order(req, &tag, &descending)) return write_error(res, *r);
  std::optional<std::string> state;
  if (req.has_param("state")) {
    state = req.get_param_value("state");
    if (!parse_job_state(*state)) {
      return write_error(
          res, ApiError::bad_request(
                   "invalid_argument",
                   "state must be queued, running, succeeded, failed or cancelled", "state"));
    }
  }
  Result<Listing<SweepRecord>> list = store_.sweeps(state, page, tag, descending);
  if (!list.ok()) return write_error(res, ApiError::from(list.status()));
  const double now = unix_now();
  json items = json::array();
  for (const SweepRecord& w : list->items) items.push_back(to_json(w, now));
  write_json(res, 200, {{"items", items}, {"total", list->total}});
}

void Api::get_sweep(const httplib::Request& req, httplib::Response& res, const Params& p) {
  int64_t id = 0;
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  if (Refusal r = path_id(p[0], "sweep", &id)) return write_error(res, *r);
  Result<SweepRecord> w = store_.sweep(id);
  if (!w.ok()) return write_error(res, ApiError::from(w.status()));
  Result<std::vector<int64_t>> jobs = store_.sweep_job_ids(id);
  if (!jobs.ok()) return write_error(res, ApiError::from(jobs.status()));
  write_json(res, 200, to_json(*w, unix_now(), &*jobs));
}

void Api::cancel_sweep(const httplib::Request& req, httplib::Response& res, const Params& p) {
  int64_t id = 0;
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  if (Refusal r = path_id(p[0], "sweep", &id)) return write_error(res, *r);
  Result<std::vector<JobRecord>> jobs = store_.sweep_jobs(id);
  if (!jobs.ok()) return write_error(res, ApiError::from(jobs.status()));
  if (jobs->empty()) {
    Result<SweepRecord> w = store_.sweep(id);
    if (!w.ok()) return write_error(res, ApiError::from(w.status()));
  }
  int64_t asked = 0;
  for (const JobRecord& j : *jobs) {
    if (is_final(j.state)) continue;
    Result<JobState> state = executor_.cancel(j.id);
    if (state.ok()) ++asked;
  }
  Result<SweepRecord> w = store_.sweep(id);
  if (!w.ok()) return write_error(res, ApiError::from(w.status()));
  Result<std::vector<int64_t>> ids = store_.sweep_job_ids(id);
  if (!ids.ok()) return write_error(res, ApiError::from(ids.status()));
  json out = to_json(*w, unix_now(), &*ids);
  out["cancelled_jobs"] = asked;
  write_json(res, 200, out);
}

void Api::sweep_open_loop(const httplib::Request& req, httplib::Response& res, const Params& p) {
  int64_t id = 0;
  if (Refusal r = check_query(req, {"checkpoint"})) return write_error(res, *r);
  CheckpointChoice which;
  if (Refusal r = checkpoint_choice(req, &which)) return write_error(res, *r);
  if (Refusal r = path_id(p[0], "sweep", &id)) return write_error(res, *r);
  Result<SweepRecord> w = store_.sweep(id);
  if (!w.ok()) return write_error(res, ApiError::from(w.status()));
  Result<std::vector<JobRecord>> jobs = sweep_results(id, which);
  if (!jobs.ok()) return write_error(res, ApiError::from(jobs.status()));
  json out = open_loop_curves(sweep_series(*w), *jobs);
  out["sweep_id"] = id;
  write_json(res, 200, out);
}

}  // namespace phri::server
