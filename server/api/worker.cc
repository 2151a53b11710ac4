// /api/v1/worker/jobs/{id}/…: what a `phri worker` started by the Slurm executor asks and
// reports. Every request carries the job's lease token (not the server's token). Reports are
// idempotent: an epoch sent twice replaces itself, the state and the checkpoint are replaced
// whole (streamed to a file as they arrive, never held in memory), and a finish repeated after
// success answers as the first one did. A finish or a failure may carry the job's "provenance"
// (jobs/provenance.h), measured on the worker's machine and kept with the job.
#include <filesystem>
#include <optional>

#include "api/api.h"
#include "api/json_shapes.h"
#include "api/request_fields.h"
#include "http/reply.h"
#include "http/upload.h"
#include "jobs/job_files.h"
#include "jobs/job_outcome.h"
#include "jobs/provenance.h"
#include "jobs/worker_protocol.h"
#include "phri/checkpoint.h"
#include "phri/file_io.h"
#include "phri/resume_state.h"
#include "store/clock.h"

namespace phri::server {
namespace {

using nlohmann::json;

ApiError not_running(const JobRecord& job) {
  return {
      409, "not_running",
      "job " + std::to_string(job.id) + " is " + to_string(job.state) + "; its worker should stop",
      "id"};
}

// The body streamed to upload (a fresh path in the data folder's tmp) as it arrives, checked by
// `valid`, then renamed over path: an upload is never held in memory, and one cut off by a
// crash is cleared with tmp at the next start.
Refusal put_checked_file(const httplib::ContentReader& body, size_t max_bytes,
                         const std::string& upload, const std::string& path, httplib::Response& res,
                         const std::function<Status(const std::string&)>& valid) {
  Status s = make_dirs(std::filesystem::path(path).parent_path().string());
  if (s.ok()) s = make_dirs(std::filesystem::path(upload).parent_path().string());
  if (!s.ok()) {
    discard_body(body);
    return ApiError::from(s);
  }
  int64_t bytes = 0;
  if (Refusal r = receive_upload(body, upload, max_bytes, res, &bytes)) return r;
  Status check = valid(upload);
  if (!check.ok()) {
    remove_all(upload);
    return ApiError::bad_request("invalid_argument", check.message(), "body");
  }
  s = rename_durable(upload, path);
  if (!s.ok()) return ApiError::from(s);
  return std::nullopt;
}

// Takes a report's "provenance" out of body into *out (left as it is when there is none or it
// is null: a worker from before provenance sends none); invalid_argument naming its field.
Refusal take_provenance(json* body, std::optional<JobProvenance>* out) {
  auto it = body->find("provenance");
  if (it == body->end()) return std::nullopt;
  if (!it->is_null()) {
    Result<JobProvenance> p = provenance_from_json(*it, "provenance");
    if (!p.ok()) return ApiError::from(p.status());
    *out = std::move(*p);
  }
  body->erase(it);
  return std::nullopt;
}

json cancel_answer(const JobRecord& job) {
  return {{"cancel", job.state != JobState::kRunning}, {"state", to_string(job.state)}};
}

}  // namespace

Refusal Api::worker_job(const httplib::Request& req, const Params& p, JobRecord* job) const {
  int64_t id = 0;
  if (Refusal r = path_id(p[0], "job", &id)) return r;
  Result<std::optional<WorkerLease>> lease = store_.lease(id);
  if (!lease.ok()) return ApiError::from(lease.status());
  const std::string header = req.get_header_value("Authorization");
  const std::string prefix = "Bearer ";
  if (!lease->has_value() || header.compare(0, prefix.size(), prefix) != 0 ||
      !same_secret(header.substr(prefix.size()), (*lease)->token)) {
    return ApiError{401, "unauthorized",
                    "this request needs the job's worker token (Authorization: Bearer <token>); "
                    "a job taken back from its worker has none",
                    "Authorization"};
  }
  Result<JobRecord> found = store_.job(id);
  if (!found.ok()) return ApiError::from(found.status());
  *job = std::move(*found);
  return std::nullopt;
}

void Api::worker_start(const httplib::Request& req, httplib::Response& res, const Params& p) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  JobRecord job;
  if (Refusal r = worker_job(req, p, &job)) return write_error(res, *r);
  Result<JobRecord> started = store_.start_leased_job(job.id, unix_now());
  if (!started.ok()) return write_error(res, ApiError::from(started.status()));
  json out = to_json(*started);
  out["config"] = started->config;
  out["dataset_id"] = started->dataset_id;
  write_json(res, 200, out);
}

void Api::worker_dataset(const httplib::Request& req, httplib::Response& res, const Params& p) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  JobRecord job;
  if (Refusal r = worker_job(req, p, &job)) return write_error(res, *r);
  // One archive on disk for all the jobs of the dataset, sent as it is read.
  Result<std::string> tar = datasets_.archive(job.dataset_id);
  if (!tar.ok()) return write_error(res, ApiError::from(tar.status()));
  std::error_code ec;
  const uintmax_t size = std::filesystem::file_size(*tar, ec);
  if (ec) return write_error(res, ApiError::from(Status::IoError(*tar + ": " + ec.message())));
  Status sent = write_file_body(res, *tar, static_cast<size_t>(size), "application/x-tar");
  if (!sent.ok()) return write_error(res, ApiError::from(sent));
}

void Api::worker_get_state(const httplib::Request& req, httplib::Response& res, const Params& p) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  JobRecord job;
  if (Refusal r = worker_job(req, p, &job)) return write_error(res, *r);
  Result<std::string> state = read_file(resume_state_path(options_.data_dir, job.id));
  if (!state.ok() && state.status().code() == Status::Code::kNotFound) {
    return write_error(res, ApiError::not_found("job " + std::to_string(job.id) +
                                                    " has no resume state yet: start at epoch 1",
                                                "state"));
  }
  if (!state.ok()) return write_error(res, ApiError::from(state.status()));
  res.status = 200;
  res.set_content(*state, "application/octet-stream");
}

Refusal Api::running_worker_job(const httplib::Request& req, const Params& p,
                                JobRecord* job) const {
  if (Refusal r = check_query(req, {})) return r;
  if (Refusal r = worker_job(req, p, job)) return r;
  if (job->state != JobState::kRunning) return not_running(*job);
  return std::nullopt;
}

void Api::worker_put_state(const httplib::Request& req, httplib::Response& res, const Params& p,
                           const httplib::ContentReader& body) {
  JobRecord job;
  if (Refusal r = running_worker_job(req, p, &job)) {
    discard_body(body);
    return write_error(res, *r);
  }
  std::vector<EpochRecord> epochs;
  Refusal r = put_checked_file(body, options_.max_upload_bytes, datasets_.temp_path("state-upload"),
                               resume_state_path(options_.data_dir, job.id), res,
                               [&epochs](const std::string& path) {
                                 Result<ResumeState> state = read_resume_state(path);
                                 if (!state.ok()) return state.status();
                                 epochs = state->epochs;
                                 return Status::Ok();
                               });
  if (r) return write_error(res, *r);
  // The state holds every epoch's record so far: a worker stopped before it sent the last
  // record loses nothing when its successor resumes from this state.
  Status s = store_.record_epochs(job.id, epochs);
  if (!s.ok()) return write_error(res, ApiError::from(s));
  res.status = 204;
}

void Api::worker_epoch(const httplib::Request& req, httplib::Response& res, const Params& p) {
  JobRecord job;
  if (Refusal r = running_worker_job(req, p, &job)) return write_error(res, *r);
  json body;
  if (Refusal r = parse_json_object(req.body, &body)) return write_error(res, *r);
  double progress = 0;
  Result<EpochRecord> record = epoch_report_from_json(body, &progress);
  if (!record.ok()) return write_error(res, ApiError::from(record.status()));
  Status s = store_.record_epoch(job.id, *record, std::min(progress, 0.999));
  if (!s.ok()) return write_error(res, ApiError::from(s));
  write_json(res, 200, cancel_answer(job));
}

void Api::worker_progress(const httplib::Request& req, httplib::Response& res, const Params& p) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  JobRecord job;
  if (Refusal r = worker_job(req, p, &job)) return write_error(res, *r);
  json body;
  if (Refusal r = parse_json_object(req.body, &body)) return write_error(res, *r);
  for (const auto& [k, v] : body.items()) {
    if (k != "progress" && k != "sample_steps") {
      return write_error(res, ApiError::bad_request("unknown_field", k + " is not a field", k));
    }
  }
  for (const char* key : {"progress", "sample_steps"}) {
    if (!body.contains(key) || !body[key].is_number() || !(body[key].get<double>() >= 0)) {
      return write_error(res, ApiError::bad_request(
                                  "wrong_type", std::string(key) + " must be a number ≥ 0", key));
    }
  }
  if (job.state == JobState::kRunning) {
    Status s = store_.update_progress(job.id, std::min(0.999, body["progress"].get<double>()));
    if (!s.ok()) return write_error(res, ApiError::from(s));
    telemetry_.add_sample_steps(body["sample_steps"].get<double>());
  }
  write_json(res, 200, cancel_answer(job));
}

void Api::worker_put_checkpoint(const httplib::Request& req, httplib::Response& res,
                                const Params& p, const httplib::ContentReader& body) {
  put_worker_checkpoint(req, res, p, body, checkpoint_path);
}

void Api::worker_put_best_checkpoint(const httplib::Request& req, httplib::Response& res,
                                     const Params& p, const httplib::ContentReader& body) {
  put_worker_checkpoint(req, res, p, body, best_checkpoint_path);
}

void Api::put_worker_checkpoint(const httplib::Request& req, httplib::Response& res,
                                const Params& p, const httplib::ContentReader& body,
                                std::string (*path_of)(const std::string&, int64_t)) {
  JobRecord job;
  if (Refusal r = running_worker_job(req, p, &job)) {
    discard_body(body);
    return write_error(res, *r);
  }
  Refusal r = put_checked_file(
      body, options_.max_upload_bytes, datasets_.temp_path("checkpoint-upload"),
      path_of(options_.data_dir, job.id) + ".partial", res, [](const std::string& path) {
        Result<SafetensorsFile> file = read_safetensors(path);
        return file.ok() ? Status::Ok() : file.status();
      });
  if (r) return write_error(res, *r);
  res.status = 204;
}

void Api::worker_finish(const httplib::Request& req, httplib::Response& res, const Params& p) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  JobRecord job;
  if (Refusal r = worker_job(req, p, &job)) return write_error(res, *r);
  // A repeated report (the first answer was lost): the job is as the first one left it.
  if (job.state == JobState::kSucceeded) return write_json(res, 200, to_json(job));
  if (job.state != JobState::kRunning) return write_error(res, not_running(job));
  json body;
  if (Refusal r = parse_json_object(req.body, &body)) return write_error(res, *r);
  std::optional<JobProvenance> provenance;
  if (Refusal r = take_provenance(&body, &provenance)) return write_error(res, *r);
  Result<TrainOutcome> outcome = result_from_json(body);
  if (!outcome.ok()) return write_error(res, ApiError::from(outcome.status()));
  Result<std::vector<EpochRecord>> epochs = store_.epochs(job.id);
  if (!epochs.ok()) return write_error(res, ApiError::from(epochs.status()));
  outcome->epochs = std::move(*epochs);
  const std::string partial = checkpoint_path(options_.data_dir, job.id) + ".partial";
  if (!std::filesystem::exists(partial)) {
    return write_error(res, ApiError::conflict("job " + std::to_string(job.id) +
                                                   ": send the checkpoint before the result",
                                               "checkpoint"));
  }
  Status s = provenance ? store_.record_provenance(job.id, *provenance) : Status::Ok();
  if (s.ok()) s = keep_succeeded(store_, options_.data_dir, job.id, *outcome, unix_now());
  if (!s.ok()) return write_error(res, ApiError::from(s));
  executor_.notify();
  Result<JobRecord> after = store_.job(job.id);
  if (!after.ok()) return write_error(res, ApiError::from(after.status()));
  write_json(res, 200, to_json(*after));
}

void Api::worker_fail(const httplib::Request& req, httplib::Response& res, const Params& p) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  JobRecord job;
  if (Refusal r = worker_job(req, p, &job)) return write_error(res, *r);
  json body;
  if (Refusal r = parse_json_object(req.body, &body)) return write_error(res, *r);
  std::optional<JobProvenance> provenance;
  if (Refusal r = take_provenance(&body, &provenance)) return write_error(res, *r);
  JsonFields fields(body);
  std::string error;
  if (Refusal r = fields.string("error", 1, 4000, &error, /*required=*/true)) {
    return write_error(res, *r);
  }
  if (Refusal r = fields.finish()) return write_error(res, *r);
  if (job.state == JobState::kFailed) return write_json(res, 200, to_json(job));
  if (job.state != JobState::kRunning) return write_error(res, not_running(job));
  Status s = provenance ? store_.record_provenance(job.id, *provenance) : Status::Ok();
  if (s.ok()) s = store_.finish_failed(job.id, error, unix_now());
  if (!s.ok()) return write_error(res, ApiError::from(s));
  executor_.notify();
  Result<JobRecord> after = store_.job(job.id);
  if (!after.ok()) return write_error(res, ApiError::from(after.status()));
  write_json(res, 200, to_json(*after));
}

}  // namespace phri::server
