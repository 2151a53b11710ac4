// /api/v1/datasets: simulate, import, list, read, delete, download.
#include <filesystem>

#include "api/api.h"
#include "api/json_shapes.h"
#include "api/request_fields.h"
#include "data/archive_import.h"
#include "http/reply.h"
#include "http/upload.h"
#include "phri/file_io.h"
#include "phri/rope_simulator.h"

namespace phri::server {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Beyond the simulator's own checks: what one request may ask the server to hold in memory
// (about 3× the paper's dataset).
constexpr int64_t kMaxSimulatedRows = 400000;
constexpr size_t kMaxName = 100;

// simulator.stance: random | arm | centered; the default when absent.
Refusal read_stance(JsonFields& fields, RopeStance* stance) {
  const json* value = fields.take("stance");
  if (value == nullptr) return std::nullopt;
  std::string name;
  if (Refusal r = json_string(*value, fields.path("stance"), 0, 100, &name)) return r;
  Result<RopeStance> parsed = parse_stance(name);
  if (!parsed.ok()) {
    return ApiError::bad_request("invalid_argument", "simulator." + parsed.status().message(),
                                 fields.path("stance"));
  }
  *stance = *parsed;
  return std::nullopt;
}

// POST /datasets body: {"name", "simulator": {"seed", "per_condition": [train, val, test],
// "steps", "stance"}}.
Refusal read_simulation(const json& body, SimulationOptions* options) {
  JsonFields fields(body);
  std::string name;
  if (Refusal r = fields.string("name", 0, kMaxName, &name)) return r;
  if (!name.empty()) options->name = name;
  const json* sim = fields.take("simulator");
  if (Refusal r = fields.finish()) return r;
  if (sim == nullptr) {
    return ApiError::bad_request("missing_field",
                                 "simulator is required (to import a dataset folder, POST a "
                                 ".tar.gz to /api/v1/datasets/import)",
                                 "simulator");
  }
  if (!sim->is_object()) {
    return ApiError::bad_request("wrong_type", "simulator must be an object", "simulator");
  }
  JsonFields s(*sim, "simulator.");
  int64_t seed = static_cast<int64_t>(options->seed);
  if (Refusal r = s.integer("seed", 0, (int64_t{1} << 53) - 1, &seed)) return r;
  options->seed = static_cast<uint64_t>(seed);
  int64_t steps = options->steps;
  if (Refusal r = s.integer("steps", 2, 100000, &steps)) return r;
  options->steps = static_cast<int>(steps);
  if (const json* per = s.take("per_condition")) {
    const std::string field = "simulator.per_condition";
    if (!per->is_array() || per->size() != 3) {
      return ApiError::bad_request(
          "wrong_type", field + " must be an array of 3 integers [train, val, test]", field);
    }
    int64_t counts[3];
    for (int i = 0; i < 3; ++i) {
      const std::string item = field + "[" + std::to_string(i) + "]";
      if (Refusal r = json_integer((*per)[i], item, i == 0 ? 1 : 0, 10000, &counts[i])) return r;
    }
    options->train = static_cast<int>(counts[0]);
    options->val = static_cast<int>(counts[1]);
    options->test = static_cast<int>(counts[2]);
  }
  if (Refusal r = read_stance(s, &options->stance)) return r;
  if (Refusal r = s.finish()) return r;
  const int64_t rows =
      int64_t{8} * (options->train + options->val + options->test) * options->steps;
  if (rows > kMaxSimulatedRows) {
    return ApiError::bad_request("out_of_range",
                                 "8 conditions × (train + val + test) × steps must be at most " +
                                     std::to_string(kMaxSimulatedRows) + " rows, got " +
                                     std::to_string(rows),
                                 "simulator.per_condition");
  }
  return std::nullopt;
}

bool is_archive_type(const std::string& content_type) {
  const std::string type = content_type.substr(0, content_type.find(';'));
  return type.empty() || type == "application/gzip" || type == "application/x-gzip" ||
         type == "application/x-tar" || type == "application/x-gtar" ||
         type == "application/octet-stream" || type == "application/x-compressed-tar" ||
         type == "application/tar+gzip";
}

json trajectory_summary(const Trajectory& t, int64_t steps, int index) {
  return {{"index", index},
          {"file", t.file},
          {"split", t.split},
          {"labels", t.labels},
          {"steps", steps}};
}

json rows_of(const MatrixD& m) {
  json out = json::array();
  for (Index r = 0; r < m.rows(); ++r) {
    json row = json::array();
    for (Index c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    out.push_back(std::move(row));
  }
  return out;
}

// A key used before answers for the request: with the dataset it made (replayed) or, when it
// came with another request, 409. True when the answer is written; false for a new key or none.
bool answered_by_key(Store& store, const IdempotencyKey& key, httplib::Response& res) {
  if (key.key.empty()) return false;
  Result<std::optional<int64_t>> made = store.dataset_for_key(key);
  if (!made.ok()) {
    write_error(res, ApiError::from(made.status()));
    return true;
  }
  if (!made->has_value()) return false;
  Result<DatasetRecord> d = store.dataset(**made);
  if (!d.ok()) {
    write_error(res, ApiError::from(d.status()));
    return true;
  }
  res.set_header("Idempotent-Replayed", "true");
  res.set_header("Location", "/api/v1/datasets/" + std::to_string(d->id));
  write_json(res, 201, to_json(*d));
  return true;
}

}  // namespace

void Api::list_datasets(const httplib::Request& req, httplib::Response& res, const Params&) {
  Page page;
  if (Refusal r = check_query(req, {"limit", "offset"})) return write_error(res, *r);
  if (Refusal r = query_page(req, &page)) return write_error(res, *r);
  Result<Listing<DatasetRecord>> list = store_.datasets(page);
  if (!list.ok()) return write_error(res, ApiError::from(list.status()));
  json items = json::array();
  for (const DatasetRecord& d : list->items) items.push_back(to_json(d));
  write_json(res, 200, {{"items", items}, {"total", list->total}});
}

void Api::create_dataset(const httplib::Request& req, httplib::Response& res, const Params&) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  json body;
  if (Refusal r = parse_json_object(req.body, &body)) return write_error(res, *r);
  SimulationOptions options;
  if (Refusal r = read_simulation(body, &options)) return write_error(res, *r);
  IdempotencyKey key;
  if (Refusal r = read_idempotency_key(req, body.dump(), &key)) return write_error(res, *r);
  if (answered_by_key(store_, key, res)) return;  // simulated once, for the first request
  Result<Dataset> dataset = simulate_rope_dataset(options);
  if (!dataset.ok()) {
    Status s = dataset.status();
    if (s.code() == Status::Code::kInvalidArgument && !s.field().empty() &&
        s.field().rfind("simulator.", 0) != 0) {
      s = s.with_field("simulator." + s.field());
    }
    return write_error(res, ApiError::from(s));
  }
  dataset->name = options.name;
  Result<DatasetRecord> record = datasets_.add(*dataset, "simulator", to_json(options), key);
  if (!record.ok()) return write_error(res, ApiError::from(record.status()));
  res.set_header("Location", "/api/v1/datasets/" + std::to_string(record->id));
  write_json(res, 201, to_json(*record));
}

void Api::import_dataset(const httplib::Request& req, httplib::Response& res, const Params&,
                         const httplib::ContentReader& body) {
  // Refusals before the body is read still read it, so that the client gets a clean answer.
  const auto refuse = [&](const ApiError& error) {
    discard_body(body);
    write_error(res, error);
  };
  if (Refusal r = check_query(req, {"name"})) return refuse(*r);
  std::string name;
  if (req.has_param("name")) {
    if (Refusal r = json_string(req.get_param_value("name"), "name", 1, kMaxName, &name)) {
      return refuse(*r);
    }
  }
  if (!is_archive_type(req.get_header_value("Content-Type"))) {
    return refuse({415, "unsupported_media_type",
                   "send the dataset folder as a .tar.gz body (Content-Type: application/gzip)",
                   "Content-Type"});
  }
  // The archive goes to a file as it arrives, is unpacked from there and validated one
  // trajectory at a time: an import never holds the dataset in memory.
  const std::string staging = datasets_.temp_path("import");
  const std::string upload = staging + ".upload";
  if (Status s = make_dirs(fs::path(upload).parent_path().string()); !s.ok()) {
    discard_body(body);
    return write_error(res, ApiError::from(s));
  }
  int64_t bytes = 0;
  if (Refusal r = receive_upload(body, upload, options_.max_upload_bytes, res, &bytes)) {
    return write_error(res, *r);
  }
  if (bytes == 0) {
    remove_all(upload);
    return write_error(res, ApiError::bad_request(
                                "invalid_archive",
                                "the body is empty; send a .tar.gz of a dataset folder", "body"));
  }
  // A retried upload (the same key, name and bytes) gets the dataset the first one made.
  IdempotencyKey key;
  if (req.has_header("Idempotency-Key")) {
    Result<std::string> digest = file_digest(upload);
    if (!digest.ok()) {
      remove_all(upload);
      return write_error(res, ApiError::from(digest.status()));
    }
    if (Refusal r = read_idempotency_key(req, "import\n" + name + "\n" + *digest, &key)) {
      remove_all(upload);
      return write_error(res, *r);
    }
    if (answered_by_key(store_, key, res)) {
      remove_all(upload);
      return;
    }
  }
  Result<std::string> folder = unpack_dataset_archive_file(upload, staging);
  remove_all(upload);
  // Validation keeps the step counts only, for the dataset's index. Jobs compute the
  // normalization when they stage the data; validation does not need it.
  std::vector<int64_t> steps;
  const auto count_steps = [&steps](const Dataset&, size_t, const Trajectory& t) {
    steps.push_back(t.obs.rows());
    return Status::Ok();
  };
  Result<Dataset> dataset =
      folder.ok() ? read_dataset_streamed(*folder, count_steps, MissingNormalization::kLeaveEmpty)
                  : Result<Dataset>(folder.status());
  if (!dataset.ok()) {
    remove_all(staging);
    const Status& s = dataset.status();
    if (s.code() == Status::Code::kIoError || s.code() == Status::Code::kInternal) {
      return write_error(res, ApiError::from(s));
    }
    return write_error(
        res, ApiError::bad_request(folder.ok() ? "invalid_dataset" : "invalid_archive", s.message(),
                                   "body"));
  }
  const json params = {{"manifest_name", dataset->name}, {"archive_bytes", bytes}};
  DatasetIndex index{*dataset, std::move(steps)};  // as the folder has it, before the renaming
  if (!name.empty()) dataset->name = name;
  Result<DatasetRecord> record =
      datasets_.add_folder(*folder, *dataset, params, std::move(index), key);
  remove_all(staging);
  if (!record.ok()) return write_error(res, ApiError::from(record.status()));
  res.set_header("Location", "/api/v1/datasets/" + std::to_string(record->id));
  write_json(res, 201, to_json(*record));
}

void Api::get_dataset(const httplib::Request& req, httplib::Response& res, const Params& p) {
  int64_t id = 0;
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  if (Refusal r = path_id(p[0], "dataset", &id)) return write_error(res, *r);
  Result<DatasetRecord> d = store_.dataset(id);
  if (!d.ok()) return write_error(res, ApiError::from(d.status()));
  json out = to_json(*d);
  std::optional<std::string> damage = datasets_.damage(id);
  if (damage) out["damaged"] = *damage;  // only on a damaged dataset
  write_json(res, 200, out);
}

Refusal Api::damaged_dataset(const httplib::Request& req) {
  const json body = json::parse(req.body, nullptr, false);
  if (!body.is_object() || !body.contains("dataset_id") ||
      !body["dataset_id"].is_number_integer()) {
    return std::nullopt;
  }
  const int64_t id = body["dataset_id"].get<int64_t>();
  if (id < 1) return std::nullopt;
  Result<std::shared_ptr<const DatasetIndex>> index = datasets_.index(id);
  if (index.ok() || index.status().code() != Status::Code::kFailedPrecondition) return std::nullopt;
  return ApiError::conflict(index.status().message(), "dataset_id");
}

void Api::delete_dataset(const httplib::Request& req, httplib::Response& res, const Params& p) {
  int64_t id = 0;
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  if (Refusal r = path_id(p[0], "dataset", &id)) return write_error(res, *r);
  Status s = store_.delete_dataset(id);
  if (!s.ok()) {
    ApiError e = ApiError::from(s);
    if (s.code() == Status::Code::kFailedPrecondition) e = ApiError::conflict(s.message(), "id");
    return write_error(res, e);
  }
  // The row is gone; the folder goes after the commit (a crash in between leaves an orphan that
  // the next start removes).
  remove_all(datasets_.folder(id));
  write_json(res, 200, {{"deleted", {{"dataset", id}}}});
}

void Api::list_trajectories(const httplib::Request& req, httplib::Response& res, const Params& p) {
  int64_t id = 0;
  Page page;
  if (Refusal r = check_query(req, {"limit", "offset"})) return write_error(res, *r);
  if (Refusal r = path_id(p[0], "dataset", &id)) return write_error(res, *r);
  if (Refusal r = query_page(req, &page)) return write_error(res, *r);
  Result<std::shared_ptr<const DatasetIndex>> d = datasets_.index(id);
  if (!d.ok()) return write_error(res, ApiError::from(d.status()));
  const auto& trajectories = (*d)->header.trajectories;
  const int64_t total = static_cast<int64_t>(trajectories.size());
  json items = json::array();
  for (int64_t i = page.offset; i < total && i < page.offset + page.limit; ++i) {
    const auto k = static_cast<size_t>(i);
    items.push_back(trajectory_summary(trajectories[k], (*d)->steps[k], static_cast<int>(i)));
  }
  write_json(res, 200, {{"items", items}, {"total", total}});
}

// The trajectory of path parameters {id}/{index}, or a refusal.
static Refusal find_trajectory(DatasetLibrary& datasets, const Api::Params& p,
                               std::shared_ptr<const DatasetIndex>* out, int* index) {
  int64_t id = 0;
  if (Refusal r = path_id(p[0], "dataset", &id)) return r;
  Result<std::shared_ptr<const DatasetIndex>> d = datasets.index(id);
  if (!d.ok()) return ApiError::from(d.status());
  int64_t i = -1;
  const int64_t n = static_cast<int64_t>((*d)->header.trajectories.size());
  const std::string& text = p[1];
  const bool digits = !text.empty() && text.size() < 10 &&
                      text.find_first_not_of("0123456789") == std::string::npos;
  if (digits) i = std::stoll(text);
  if (i < 0 || i >= n) {
    return ApiError::not_found("dataset " + std::to_string(id) + " has no trajectory \"" + text +
                                   "\" (indices 0 to " + std::to_string(n - 1) + ")",
                               "index");
  }
  *out = *d;
  *index = static_cast<int>(i);
  return std::nullopt;
}

void Api::get_trajectory(const httplib::Request& req, httplib::Response& res, const Params& p) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  std::shared_ptr<const DatasetIndex> d;
  int index = 0;
  if (Refusal r = find_trajectory(datasets_, p, &d, &index)) return write_error(res, *r);
  Result<Trajectory> t = datasets_.trajectory(std::stoll(p[0]), *d, static_cast<size_t>(index));
  if (!t.ok()) return write_error(res, ApiError::from(t.status()));
  json out = trajectory_summary(*t, t->obs.rows(), index);
  out["obs"] = rows_of(t->obs);
  out["act"] = rows_of(t->act);
  write_json(res, 200, out);
}

void Api::get_trajectory_csv(const httplib::Request& req, httplib::Response& res, const Params& p) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  std::shared_ptr<const DatasetIndex> d;
  int index = 0;
  if (Refusal r = find_trajectory(datasets_, p, &d, &index)) return write_error(res, *r);
  // Read through the library first: a file that no longer parses is refused, not sent.
  Result<Trajectory> t = datasets_.trajectory(std::stoll(p[0]), *d, static_cast<size_t>(index));
  if (!t.ok()) return write_error(res, ApiError::from(t.status()));
  const std::string& file = d->header.trajectories[static_cast<size_t>(index)].file;
  const std::string folder = datasets_.folder(std::stoll(p[0]));
  const std::string path = (fs::path(folder) / file).string();
  if (!is_inside(folder, path)) {
    return write_error(
        res, ApiError::not_found("the trajectory's file is not in the data folder", "index"));
  }
  Result<std::string> bytes = read_file(path);
  if (!bytes.ok()) return write_error(res, ApiError::from(bytes.status()));
  res.set_header("Content-Disposition", "attachment; filename=\"" + file + "\"");
  res.status = 200;
  res.set_content(std::move(*bytes), "text/csv");
}

}  // namespace phri::server
