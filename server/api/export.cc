// A sweep's results as CSV (table.csv, jobs.csv, metrics.csv: a header row, numbers in
// shortest round-trip form, an empty cell for a missing value, a column per grid key) and several
// sweeps' tables side by side (GET /compare?sweeps=…).
#include <charconv>
#include <cmath>
#include <iterator>
#include <optional>
#include <set>
#include <sstream>

#include "api/api.h"
#include "api/json_shapes.h"
#include "api/request_fields.h"
#include "http/reply.h"
#include "phri/csv_text.h"

namespace phri::server {
namespace {

using nlohmann::json;

std::string cell(double v) {
  if (!std::isfinite(v)) return "";
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string cell(const json& v) {
  if (v.is_number()) return cell(v.get<double>());
  if (v.is_string()) {
    return csv_field(v.get<std::string>());
  }
  return v.is_null() ? "" : v.dump();
}

std::string line(const std::vector<std::string>& cells) {
  std::string out;
  for (size_t i = 0; i < cells.size(); ++i) out += (i ? "," : "") + cells[i];
  return out + "\n";
}

// The grid's keys, in the order of their columns (alphabetical); none without a grid.
std::vector<std::string> grid_keys(const SweepRecord& sweep) {
  std::vector<std::string> keys;
  for (auto it = sweep.grid.begin(); it != sweep.grid.end(); ++it) keys.push_back(it.key());
  return keys;
}

// The cells of a grid point under the grid's columns (empty where it has no value).
void add_grid_cells(const std::vector<std::string>& keys, const json& point,
                    std::vector<std::string>* cells) {
  for (const std::string& k : keys) {
    cells->push_back(point.is_object() && point.contains(k) ? cell(point[k]) : "");
  }
}

// jobs.csv's provenance columns, after `seconds`.
const char* const kProvenanceColumns[] = {
    "provenance_version", "provenance_commit", "executor",          "host", "threads",
    "cpu_seconds",        "peak_rss_mb",       "train_wall_seconds"};

// The cells of a job's provenance under kProvenanceColumns (empty without one).
void add_provenance_cells(const std::optional<JobProvenance>& p, std::vector<std::string>* cells) {
  if (!p) {
    cells->insert(cells->end(), std::size(kProvenanceColumns), "");
    return;
  }
  for (const std::string& c :
       {cell(json(p->version)), cell(json(p->commit)), cell(json(p->executor)), cell(json(p->host)),
        std::to_string(p->threads), cell(p->cpu_seconds), cell(p->peak_rss_mb),
        cell(p->train_wall_seconds)}) {
    cells->push_back(c);
  }
}

void write_csv(httplib::Response& res, const std::string& body, const std::string& filename) {
  res.set_header("Content-Disposition", "attachment; filename=\"" + filename + "\"");
  res.status = 200;
  res.set_content(body, "text/csv");
}

Refusal find_sweep(Store& store, const std::string& text, SweepRecord* out,
                   const char* field = "id") {
  int64_t id = 0;
  if (Refusal r = path_id(text, "sweep", &id)) {
    r->field = field;
    return r;
  }
  Result<SweepRecord> sweep = store.sweep(id);
  if (!sweep.ok()) {
    ApiError e = ApiError::from(sweep.status());
    e.field = field;
    return e;
  }
  *out = std::move(*sweep);
  return std::nullopt;
}

}  // namespace

void Api::sweep_table_csv(const httplib::Request& req, httplib::Response& res, const Params& p) {
  if (Refusal r = check_query(req, {"checkpoint"})) return write_error(res, *r);
  CheckpointChoice which;
  if (Refusal r = checkpoint_choice(req, &which)) return write_error(res, *r);
  SweepRecord sweep;
  if (Refusal r = find_sweep(store_, p[0], &sweep)) return write_error(res, *r);
  Result<json> table = table_json(sweep, which);
  if (!table.ok()) return write_error(res, ApiError::from(table.status()));
  const std::vector<std::string> keys = grid_keys(sweep);
  std::vector<std::string> head = {"condition"};
  head.insert(head.end(), keys.begin(), keys.end());
  head.push_back("n");
  for (const json& m : (*table)["metrics"]) {
    const std::string name = m.get<std::string>();
    for (const char* part : {"mean", "median", "std", "p", "hl_shift", "hl_low", "hl_high"}) {
      head.push_back(name + "_" + part);
    }
  }
  std::string csv = line(head);
  for (const json& row : (*table)["rows"]) {
    std::vector<std::string> cells = {cell(row["condition"])};
    add_grid_cells(keys, row["grid"], &cells);
    cells.push_back(cell(row["n"]));
    for (const json& m : (*table)["metrics"]) {
      const json& c = row[m.get<std::string>()];
      const json hl = c.contains("hl") && c["hl"].is_object() ? c["hl"] : json::object();
      for (const json& v : {c.value("mean", json()), c.value("median", json()),
                            c.value("std", json()), c.value("p", json()), hl.value("shift", json()),
                            hl.value("low", json()), hl.value("high", json())}) {
        cells.push_back(cell(v));
      }
    }
    csv += line(cells);
  }
  write_csv(res, csv, "sweep-" + std::to_string(sweep.id) + "-table.csv");
}

void Api::sweep_jobs_csv(const httplib::Request& req, httplib::Response& res, const Params& p) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  SweepRecord sweep;
  if (Refusal r = find_sweep(store_, p[0], &sweep)) return write_error(res, *r);
  Result<std::vector<JobRecord>> jobs = store_.sweep_jobs(sweep.id);
  if (!jobs.ok()) return write_error(res, ApiError::from(jobs.status()));
  const std::vector<std::string> keys = grid_keys(sweep);
  std::vector<std::string> head = {"job_id", "condition", "seed"};
  head.insert(head.end(), keys.begin(), keys.end());
  head.push_back("state");
  for (const auto& [name, value] : named_metrics(SplitMetrics{})) head.push_back("test_" + name);
  head.push_back("seconds");
  head.insert(head.end(), std::begin(kProvenanceColumns), std::end(kProvenanceColumns));
  std::string csv = line(head);
  for (const JobRecord& j : *jobs) {
    std::vector<std::string> cells = {std::to_string(j.id), cell(json(j.condition)),
                                      std::to_string(j.seed)};
    add_grid_cells(keys, j.grid, &cells);
    cells.push_back(to_string(j.state));
    for (const auto& [name, value] : named_metrics(j.test ? *j.test : SplitMetrics{})) {
      cells.push_back(j.test ? cell(value) : "");
    }
    cells.push_back(j.started_at && j.finished_at ? cell(*j.finished_at - *j.started_at) : "");
    add_provenance_cells(j.provenance, &cells);
    csv += line(cells);
  }
  write_csv(res, csv, "sweep-" + std::to_string(sweep.id) + "-jobs.csv");
}

void Api::sweep_metrics_csv(const httplib::Request& req, httplib::Response& res, const Params& p) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  SweepRecord sweep;
  if (Refusal r = find_sweep(store_, p[0], &sweep)) return write_error(res, *r);
  Result<std::vector<JobRecord>> jobs = store_.sweep_jobs(sweep.id);
  if (!jobs.ok()) return write_error(res, ApiError::from(jobs.status()));
  Result<std::vector<JobEpochs>> epochs = store_.sweep_epochs(sweep.id);
  if (!epochs.ok()) return write_error(res, ApiError::from(epochs.status()));
  std::map<int64_t, const JobRecord*> by_id;
  for (const JobRecord& j : *jobs) by_id[j.id] = &j;
  const std::vector<std::string> keys = grid_keys(sweep);
  std::vector<std::string> head = {"job_id", "condition", "seed"};
  head.insert(head.end(), keys.begin(), keys.end());
  for (const char* c : {"epoch", "split", "metric", "value"}) head.push_back(c);
  std::string csv = line(head);
  const auto row = [&](const JobRecord& j, int epoch, const char* split, const std::string& metric,
                       double value) {
    std::vector<std::string> cells = {std::to_string(j.id), cell(json(j.condition)),
                                      std::to_string(j.seed)};
    add_grid_cells(keys, j.grid, &cells);
    for (std::string c : {std::to_string(epoch), std::string(split), metric, cell(value)}) {
      cells.push_back(std::move(c));
    }
    csv += line(cells);
  };
  for (const JobEpochs& je : *epochs) {
    auto it = by_id.find(je.job_id);
    if (it == by_id.end()) continue;
    for (const EpochRecord& e : je.epochs) {
      row(*it->second, e.epoch, "train", "loss", e.loss);
      row(*it->second, e.epoch, "val", "loss", e.val_loss);
      for (const auto& [name, value] : named_metrics(e.val))
        row(*it->second, e.epoch, "val", name, value);
    }
  }
  for (const JobRecord& j : *jobs) {
    if (!j.test) continue;
    for (const auto& [name, value] : named_metrics(*j.test)) row(j, j.epoch, "test", name, value);
  }
  write_csv(res, csv, "sweep-" + std::to_string(sweep.id) + "-metrics.csv");
}

void Api::compare(const httplib::Request& req, httplib::Response& res, const Params&) {
  if (Refusal r = check_query(req, {"sweeps"})) return write_error(res, *r);
  if (!req.has_param("sweeps")) {
    return write_error(
        res, ApiError::bad_request("missing_field",
                                   "sweeps (2 to 10 comma-separated ids) is required", "sweeps"));
  }
  std::vector<std::string> ids;
  std::stringstream in(req.get_param_value("sweeps"));
  for (std::string id; std::getline(in, id, ',');) ids.push_back(id);
  if (ids.size() < 2 || ids.size() > 10 ||
      std::set<std::string>(ids.begin(), ids.end()).size() != ids.size()) {
    return write_error(
        res, ApiError::bad_request("out_of_range", "sweeps takes 2 to 10 distinct ids", "sweeps"));
  }
  json out = json::array();
  for (const std::string& id : ids) {
    SweepRecord sweep;
    if (Refusal r = find_sweep(store_, id, &sweep, "sweeps")) return write_error(res, *r);
    Result<json> table = table_json(sweep);
    if (!table.ok()) return write_error(res, ApiError::from(table.status()));
    out.push_back({{"id", sweep.id},
                   {"name", sweep.name},
                   {"preset", sweep.preset},
                   {"dataset_id", sweep.dataset_id},
                   {"config", sweep.config},
                   {"overrides", sweep.overrides},
                   {"grid", sweep.grid},
                   {"state", sweep.state},
                   {"table", *table}});
  }
  write_json(res, 200, {{"sweeps", out}});
}

}  // namespace phri::server
