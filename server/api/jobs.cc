// /api/v1/jobs: list, read, name/notes/tags, cancel, retry, metrics, latents, checkpoint, open-loop
// paths.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <set>

#include "api/annotation.h"
#include "api/api.h"
#include "api/json_shapes.h"
#include "api/request_fields.h"
#include "http/reply.h"
#include "jobs/checkpoint_check.h"
#include "jobs/job_files.h"
#include "phri/checkpoint.h"
#include "phri/file_io.h"
#include "phri/open_loop.h"

namespace phri::server {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

ApiError not_ready(const JobRecord& job, const std::string& what) {
  return {409, "not_ready",
          "job " + std::to_string(job.id) + " is " + to_string(job.state) + "; its " + what +
              " exists once it has succeeded",
          "id"};
}

// The job of the path's {id}, or a refusal.
Refusal find_job(Store& store, const Api::Params& p, JobRecord* out) {
  int64_t id = 0;
  if (Refusal r = path_id(p[0], "job", &id)) return r;
  Result<JobRecord> job = store.job(id);
  if (!job.ok()) return ApiError::from(job.status());
  *out = std::move(*job);
  return std::nullopt;
}

// ?split=train|val|test|all (default test) → the store's filter.
Refusal read_split(const httplib::Request& req, std::optional<std::string>* out) {
  const std::string split = req.has_param("split") ? req.get_param_value("split") : "test";
  if (split != "train" && split != "val" && split != "test" && split != "all") {
    return ApiError::bad_request("invalid_argument", "split must be train, val, test or all",
                                 "split");
  }
  if (split != "all") *out = split;
  return std::nullopt;
}

// The succeeded job's latents of the requested split, or a refusal.
Refusal job_latents(Store& store, const httplib::Request& req, const Api::Params& p, JobRecord* job,
                    std::vector<LatentTrajectory>* out) {
  if (Refusal r = check_query(req, {"split"})) return r;
  if (Refusal r = find_job(store, p, job)) return r;
  std::optional<std::string> split;
  if (Refusal r = read_split(req, &split)) return r;
  if (job->state != JobState::kSucceeded) return not_ready(*job, "latent");
  Result<std::vector<LatentTrajectory>> latents = store.latents(job->id, split);
  if (!latents.ok()) return ApiError::from(latents.status());
  *out = std::move(*latents);
  return std::nullopt;
}

// 410 when the succeeded job's checkpoint is missing or damaged (logged): bytes other than those
// the job wrote are never served or loaded.
Refusal checkpoint_refusal(const std::string& data_dir, const JobRecord& job) {
  std::optional<CheckpointProblem> problem = checkpoint_problem(data_dir, job);
  if (!problem) return std::nullopt;
  std::cerr << "phri: " << problem->message << "\n";
  return ApiError::gone(problem->code, problem->message);
}

}  // namespace

void Api::list_jobs(const httplib::Request& req, httplib::Response& res, const Params&) {
  if (Refusal r = check_query(req, {"sweep_id", "state", "limit", "offset", "tag", "order"})) {
    return write_error(res, *r);
  }
  Page page;
  if (Refusal r = query_page(req, &page)) return write_error(res, *r);
  std::optional<std::string> tag;
  bool descending = false;
  if (Refusal r = read_list_order(req, &tag, &descending)) return write_error(res, *r);
  std::optional<int64_t> sweep_id;
  if (req.has_param("sweep_id")) {
    int64_t id = 0;
    if (Refusal r = query_integer(req, "sweep_id", 0, 1, INT64_MAX, &id)) {
      return write_error(res, *r);
    }
    Result<SweepRecord> w = store_.sweep(id);
    if (!w.ok()) return write_error(res, ApiError::from(w.status().with_field("sweep_id")));
    sweep_id = id;
  }
  std::optional<JobState> state;
  if (req.has_param("state")) {
    state = parse_job_state(req.get_param_value("state"));
    if (!state) {
      return write_error(
          res, ApiError::bad_request(
                   "invalid_argument",
                   "state must be queued, running, succeeded, failed or cancelled", "state"));
    }
  }
  Result<Listing<JobRecord>> list = store_.jobs(sweep_id, state, page, tag, descending);
  if (!list.ok()) return write_error(res, ApiError::from(list.status()));
  json items = json::array();
  for (const JobRecord& j : list->items) items.push_back(to_json(j));
  write_json(res, 200, {{"items", items}, {"total", list->total}});
}

void Api::get_job(const httplib::Request& req, httplib::Response& res, const Params& p) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  JobRecord job;
  if (Refusal r = find_job(store_, p, &job)) return write_error(res, *r);
  write_json(res, 200, to_json(job));
}

void Api::patch_job(const httplib::Request& req, httplib::Response& res, const Params& p) {
  int64_t id = 0;
  Annotation a;
  if (Refusal r = read_patch(req, p[0], "job", &id, &a)) return write_error(res, *r);
  Status s = store_.update_job(id, a.name, a.notes, a.tags);
  if (!s.ok()) return write_error(res, ApiError::from(s));
  get_job(req, res, p);
}

void Api::cancel_job(const httplib::Request& req, httplib::Response& res, const Params& p) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  JobRecord job;
  if (Refusal r = find_job(store_, p, &job)) return write_error(res, *r);
  Result<JobState> state = executor_.cancel(job.id);
  if (!state.ok()) return write_error(res, ApiError::from(state.status()));
  Result<JobRecord> after = store_.job(job.id);
  if (!after.ok()) return write_error(res, ApiError::from(after.status()));
  json out = to_json(*after);
  // A running job stops at its next optimizer step; until then its state still reads running.
  out["stopping"] = *state == JobState::kRunning && after->state == JobState::kRunning;
  write_json(res, 200, out);
}

void Api::retry_job(const httplib::Request& req, httplib::Response& res, const Params& p) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  JobRecord job;
  if (Refusal r = find_job(store_, p, &job)) return write_error(res, *r);
  Status s = executor_.retry(job.id);
  if (!s.ok()) return write_error(res, ApiError::from(s));
  Result<JobRecord> after = store_.job(job.id);
  if (!after.ok()) return write_error(res, ApiError::from(after.status()));
  write_json(res, 200, to_json(*after));
}

void Api::job_metrics(const httplib::Request& req, httplib::Response& res, const Params& p) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  JobRecord job;
  if (Refusal r = find_job(store_, p, &job)) return write_error(res, *r);
  Result<std::vector<EpochRecord>> epochs = store_.epochs(job.id);
  if (!epochs.ok()) return write_error(res, ApiError::from(epochs.status()));
  json list = json::array();
  for (const EpochRecord& e : *epochs) list.push_back(to_json(e));
  write_json(res, 200,
             {{"job_id", job.id},
              {"condition", job.condition},
              {"seed", job.seed},
              {"state", to_string(job.state)},
              {"epochs", list},
              {"test", job.test ? to_json(*job.test) : json(nullptr)},
              {"best_epoch", job.best_epoch > 0 ? json(job.best_epoch) : json(nullptr)},
              {"best_test", job.best_test ? to_json(*job.best_test) : json(nullptr)}});
}

void Api::job_metrics_csv(const httplib::Request& req, httplib::Response& res, const Params& p) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  JobRecord job;
  if (Refusal r = find_job(store_, p, &job)) return write_error(res, *r);
  Result<std::vector<EpochRecord>> epochs = store_.epochs(job.id);
  if (!epochs.ok()) return write_error(res, ApiError::from(epochs.status()));
  std::string csv = "epoch,loss,val_obs_mse,val_action_mse,val_policy_mse,seconds";
  for (const char* name : {"rollout_obs_mse", "dyn_rollout_obs_mse"}) {
    for (int k : kReportedHorizons) csv += ",val_" + std::string(name) + "_k" + std::to_string(k);
  }
  csv += ",val_loss\n";
  for (const EpochRecord& e : *epochs) {
    csv += std::to_string(e.epoch) + "," + number(e.loss) + "," + number(e.val.obs_mse) + "," +
           number(e.val.action_mse) + "," + number(e.val.policy_mse) + "," + number(e.seconds);
    for (const std::vector<double>* curve : {&e.val.rollout_obs_mse, &e.val.dyn_rollout_obs_mse}) {
      for (int k : kReportedHorizons) csv += "," + number(at_horizon(*curve, k));
    }
    csv += "," + number(e.val_loss) + "\n";
  }
  res.set_header("Content-Disposition",
                 "attachment; filename=\"job-" + std::to_string(job.id) + "-metrics.csv\"");
  res.status = 200;
  res.set_content(csv, "text/csv");
}

void Api::job_latent(const httplib::Request& req, httplib::Response& res, const Params& p) {
  JobRecord job;
  std::vector<LatentTrajectory> latents;
  if (Refusal r = job_latents(store_, req, p, &job, &latents)) return write_error(res, *r);
  json list = json::array();
  int state_dim = 0;
  for (const LatentTrajectory& l : latents) {
    state_dim = static_cast<int>(l.states.cols());
    json states = json::array();
    for (Index t = 0; t < l.states.rows(); ++t) {
      json row = json::array();
      for (Index k = 0; k < l.states.cols(); ++k) row.push_back(l.states(t, k));
      states.push_back(std::move(row));
    }
    list.push_back({{"trajectory", l.trajectory},
                    {"split", l.split},
                    {"labels", l.labels},
                    {"states", std::move(states)}});
  }
  write_json(res, 200,
             {{"job_id", job.id},
              {"condition", job.condition},
              {"seed", job.seed},
              {"state_dim", state_dim},
              {"trajectories", list}});
}

void Api::job_latent_tsv(const httplib::Request& req, httplib::Response& res, const Params& p) {
  JobRecord job;
  std::vector<LatentTrajectory> latents;
  if (Refusal r = job_latents(store_, req, p, &job, &latents)) return write_error(res, *r);
  std::string tsv;
  for (const LatentTrajectory& l : latents) {
    for (Index t = 0; t < l.states.rows(); ++t) {
      for (Index k = 0; k < l.states.cols(); ++k) {
        if (k > 0) tsv += '\t';
        tsv += number(l.states(t, k));
      }
      tsv += '\n';
    }
  }
  res.set_header("Content-Disposition",
                 "attachment; filename=\"job-" + std::to_string(job.id) + "-latent.tsv\"");
  res.status = 200;
  res.set_content(tsv, "text/tab-separated-values");
}

void Api::job_latent_meta_tsv(const httplib::Request& req, httplib::Response& res,
                              const Params& p) {
  JobRecord job;
  std::vector<LatentTrajectory> latents;
  if (Refusal r = job_latents(store_, req, p, &job, &latents)) return write_error(res, *r);
  std::set<std::string> keys;
  for (const LatentTrajectory& l : latents) {
    for (const auto& [k, v] : l.labels) keys.insert(k);
  }
  // TensorBoard's projector reads a header row when there is more than one column.
  std::string tsv = "trajectory\tsplit\tstep\tcondition";
  for (const std::string& k : keys) tsv += "\t" + k;
  tsv += '\n';
  for (const LatentTrajectory& l : latents) {
    std::string labels;
    for (const std::string& k : keys) {
      auto it = l.labels.find(k);
      labels += "\t" + (it == l.labels.end() ? std::string() : it->second);
    }
    for (Index t = 0; t < l.states.rows(); ++t) {
      tsv += std::to_string(l.trajectory) + "\t" + l.split + "\t" + std::to_string(t) + "\t" +
             job.condition + labels + "\n";
    }
  }
  res.set_header("Content-Disposition",
                 "attachment; filename=\"job-" + std::to_string(job.id) + "-latent-meta.tsv\"");
  res.status = 200;
  res.set_content(tsv, "text/tab-separated-values");
}

void Api::job_checkpoint(const httplib::Request& req, httplib::Response& res, const Params& p) {
  if (Refusal r = check_query(req, {"checkpoint"})) return write_error(res, *r);
  CheckpointChoice which;
  if (Refusal r = checkpoint_choice(req, &which)) return write_error(res, *r);
  JobRecord job;
  if (Refusal r = find_job(store_, p, &job)) return write_error(res, *r);
  if (job.state != JobState::kSucceeded) return write_error(res, not_ready(job, "checkpoint"));
  if (Refusal r = checkpoint_refusal(options_.data_dir, job)) return write_error(res, *r);
  const bool best = which == CheckpointChoice::kBest;
  const std::string path = best ? best_checkpoint_path(options_.data_dir, job.id)
                                : checkpoint_path(options_.data_dir, job.id);
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (ec && best) {
    return write_error(
        res, ApiError::gone("missing_file", "job " + std::to_string(job.id) +
                                                " has no best epoch's checkpoint (it was trained "
                                                "before they were kept)"));
  }
  if (ec) {
    return write_error(
        res, ApiError::gone("missing_file", "job " + std::to_string(job.id) +
                                                "'s checkpoint is gone: " + ec.message()));
  }
  std::string digest = job.checkpoint_etag;
  if (best) {
    Result<std::string> d = file_digest(path);
    if (!d.ok()) return write_error(res, ApiError::from(d.status()));
    digest = *d;
  }
  const std::string etag = "\"" + digest + "\"";
  res.set_header("ETag", etag);
  res.set_header("Cache-Control", "no-cache");
  if (req.get_header_value("If-None-Match") == etag) {
    res.status = 304;
    return;
  }
  res.set_header("Content-Disposition",
                 "attachment; filename=\"phri-job-" + std::to_string(job.id) + "-seed" +
                     std::to_string(job.seed) + (best ? "-best" : "") + ".safetensors\"");
  Status sent = write_file_body(res, path, static_cast<size_t>(size), "application/octet-stream");
  if (!sent.ok()) return write_error(res, ApiError::from(sent));
}

namespace {

// A normalization vector of the checkpoint's config ("obs_mean", …), size n.
Result<VectorD> normalization_vector(const json& config, const char* key, Index n) {
  const json& norm = config.contains("normalization") ? config["normalization"] : json();
  if (!norm.is_object() || !norm.contains(key) || !norm[key].is_array() ||
      static_cast<Index>(norm[key].size()) != n) {
    return Status::InvalidArgument(std::string("the checkpoint's normalization has no ") + key);
  }
  VectorD v(n);
  for (Index i = 0; i < n; ++i) v[i] = norm[key][i].is_number() ? norm[key][i].get<double>() : 1;
  return v;
}

// (raw − mean) / std, per column, as float.
MatrixF normalized(const MatrixD& raw, const VectorD& mean, const VectorD& std) {
  return ((raw.rowwise() - mean.transpose()).array().rowwise() / std.transpose().array())
      .matrix()
      .cast<float>();
}

json rows_json(const MatrixD& m) {
  json out = json::array();
  for (Index r = 0; r < m.rows(); ++r) {
    out.push_back(std::vector<double>(m.row(r).data(), m.row(r).data() + m.cols()));
  }
  return out;
}

}  // namespace

void Api::job_open_loop(const httplib::Request& req, httplib::Response& res, const Params& p) {
  if (Refusal r = check_query(req, {"trajectory", "start", "horizon", "kind"})) {
    return write_error(res, *r);
  }
  JobRecord job;
  if (Refusal r = find_job(store_, p, &job)) return write_error(res, *r);
  const std::string kind_text = req.has_param("kind") ? req.get_param_value("kind") : "memory";
  if (kind_text != "memory" && kind_text != "dynamics") {
    return write_error(
        res, ApiError::bad_request("invalid_argument", "kind must be memory or dynamics", "kind"));
  }
  int64_t start = 0, horizon = 0, index = 0;
  if (Refusal r = query_integer(req, "horizon", 30, 1, 300, &horizon)) return write_error(res, *r);
  if (Refusal r = query_integer(req, "start", 30, 0, 1000000, &start)) return write_error(res, *r);
  if (Refusal r = query_integer(req, "trajectory", -1, 0, 1000000, &index)) {
    return write_error(res, *r);
  }
  if (!req.has_param("trajectory")) {
    return write_error(
        res, ApiError::bad_request("missing_field", "trajectory (a dataset index) is required",
                                   "trajectory"));
  }
  if (job.state != JobState::kSucceeded) return write_error(res, not_ready(job, "model"));
  Result<std::shared_ptr<const DatasetIndex>> d = datasets_.index(job.dataset_id);
  if (!d.ok()) return write_error(res, ApiError::from(d.status()));
  if (index >= static_cast<int64_t>((*d)->header.trajectories.size())) {
    return write_error(res, ApiError::not_found("dataset " + std::to_string(job.dataset_id) +
                                                    " has no trajectory " + std::to_string(index),
                                                "trajectory"));
  }
  if (Refusal r = checkpoint_refusal(options_.data_dir, job)) return write_error(res, *r);
  Result<SafetensorsFile> file = read_safetensors(checkpoint_path(options_.data_dir, job.id));
  if (!file.ok()) return write_error(res, ApiError::from(file.status()));
  Result<CheckpointModel> loaded = model_from_checkpoint(*file);
  if (!loaded.ok()) return write_error(res, ApiError::from(loaded.status()));
  Result<Trajectory> t = datasets_.trajectory(job.dataset_id, **d, static_cast<size_t>(index));
  if (!t.ok()) return write_error(res, ApiError::from(t.status()));
  const json& config = loaded->config;
  Result<VectorD> om = normalization_vector(config, "obs_mean", t->obs.cols());
  Result<VectorD> os = normalization_vector(config, "obs_std", t->obs.cols());
  Result<VectorD> am = normalization_vector(config, "act_mean", t->act.cols());
  Result<VectorD> as = normalization_vector(config, "act_std", t->act.cols());
  for (const Result<VectorD>* v : {&om, &os, &am, &as}) {
    if (!v->ok()) return write_error(res, ApiError::from(v->status()));
  }
  const MatrixF obs = normalized(t->obs, *om, *os);
  const MatrixF act = normalized(t->act, *am, *as);
  const OpenLoopKind kind = kind_text == "memory" ? OpenLoopKind::kMemory : OpenLoopKind::kDynamics;
  Result<MatrixF> pred = predict_open_loop(loaded->model, obs, act, static_cast<int>(start),
                                           static_cast<int>(horizon), kind);
  if (!pred.ok()) return write_error(res, ApiError::from(pred.status()));
  std::vector<double> mse;
  for (Index k = 0; k < pred->rows(); ++k) {
    mse.push_back((pred->row(k) - obs.row(start + 1 + k)).cast<double>().squaredNorm() /
                  static_cast<double>(obs.cols()));
  }
  // Back to raw units.
  const MatrixD raw_pred =
      (pred->cast<double>().array().rowwise() * os->transpose().array()).matrix().rowwise() +
      om->transpose();
  write_json(res, 200,
             {{"job_id", job.id},
              {"trajectory", index},
              {"split", t->split},
              {"labels", t->labels},
              {"kind", kind_text},
              {"start", start},
              {"horizon", horizon},
              {"observed", rows_json(t->obs.middleRows(start, horizon + 1))},
              {"predicted", rows_json(raw_pred)},
              {"mse", mse}});
}

}  // namespace phri::server
