// /api/v1/sweeps: create (idempotent with Idempotency-Key), list, read, cancel, open-loop curves.
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <set>

#include "analysis/sweep_curves.h"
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
    if (!s.ok()) {
      const bool unknown = s.message().rfind("unknown config key", 0) == 0;
      ApiError e = ApiError::from(s);
      if (unknown) e.code = "unknown_field";
      return e;
    }
    out->overrides = *overrides;
  }
  if (Refusal r = f.finish()) return r;
  out->config = to_json(*config);
  return std::nullopt;
}

constexpr size_t kMaxNotes = 10000;
constexpr size_t kMaxTags = 32;

// A tag: 1 to 32 characters, a letter or digit first, then letters, digits and . _ : -.
bool valid_tag(const std::string& t) {
  if (t.empty() || t.size() > 32 || !std::isalnum(static_cast<unsigned char>(t[0]))) return false;
  for (unsigned char c : t) {
    if (!std::isalnum(c) && c != '.' && c != '_' && c != ':' && c != '-') return false;
  }
  return true;
}

Refusal tag_error(const std::string& field, const std::string& tag) {
  return ApiError::bad_request("invalid_argument",
                               "a tag is 1 to 32 letters, digits, '.', '_', ':' or '-', starting "
                               "with a letter or digit; \"" +
                                   tag.substr(0, 40) + "\" is not one",
                               field);
}

// The body of PATCH /sweeps/{id} or /jobs/{id}: name, notes, tags (duplicates dropped, order
// kept), each optional.
struct Annotation {
  std::optional<std::string> name, notes;
  std::optional<std::vector<std::string>> tags;
};

Refusal read_annotation(const json& body, Annotation* out) {
  JsonFields f(body);
  std::string name;
  if (body.contains("name") && !body["name"].is_null()) {
    if (Refusal r = f.string("name", 0, kMaxName, &name)) return r;
    out->name = name;
  }
  if (const json* notes = f.take("notes")) {
    if (!notes->is_string()) {
      return ApiError::bad_request("wrong_type", "notes must be a string", "notes");
    }
    if (notes->get<std::string>().size() > kMaxNotes) {
      return ApiError::bad_request("out_of_range", "notes may hold at most 10000 bytes", "notes");
    }
    out->notes = notes->get<std::string>();
  }
  if (const json* tags = f.take("tags")) {
    if (!tags->is_array()) {
      return ApiError::bad_request("wrong_type", "tags must be a list of strings", "tags");
    }
    if (tags->size() > kMaxTags) {
      return ApiError::bad_request("out_of_range", "at most 32 tags", "tags");
    }
    std::vector<std::string> list;
    for (size_t i = 0; i < tags->size(); ++i) {
      const std::string field = "tags[" + std::to_string(i) + "]";
      if (!(*tags)[i].is_string()) {
        return ApiError::bad_request("wrong_type", field + " must be a string", field);
      }
      const std::string t = (*tags)[i].get<std::string>();
      if (!valid_tag(t)) return tag_error(field, t);
      if (std::find(list.begin(), list.end(), t) == list.end()) list.push_back(t);
    }
    out->tags = list;
  }
  return f.finish();
}

}  // namespace

void Api::patch_sweep(const httplib::Request& req, httplib::Response& res, const Params& p) {
  int64_t id = 0;
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  if (Refusal r = path_id(p[0], "sweep", &id)) return write_error(res, *r);
  json body;
  if (Refusal r = parse_json_object(req.body, &body)) return write_error(res, *r);
  Annotation a;
  if (Refusal r = read_annotation(body, &a)) return write_error(res, *r);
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
  if (req.has_param("tag")) {
    tag = req.get_param_value("tag");
    if (!valid_tag(*tag)) return write_error(res, *tag_error("tag", *tag));
  }
  const std::string order = req.has_param("order") ? req.get_param_value("order") : "asc";
  if (order != "asc" && order != "desc") {
    return write_error(
        res, ApiError::bad_request("invalid_argument", "order must be asc or desc", "order"));
  }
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
  Result<Listing<SweepRecord>> list = store_.sweeps(state, page, tag, order == "desc");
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
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  if (Refusal r = path_id(p[0], "sweep", &id)) return write_error(res, *r);
  Result<SweepRecord> w = store_.sweep(id);
  if (!w.ok()) return write_error(res, ApiError::from(w.status()));
  Result<std::vector<JobRecord>> jobs = store_.sweep_jobs(id);
  if (!jobs.ok()) return write_error(res, ApiError::from(jobs.status()));
  json out = open_loop_curves(w->conditions, *jobs);
  out["sweep_id"] = id;
  write_json(res, 200, out);
}

}  // namespace phri::server
