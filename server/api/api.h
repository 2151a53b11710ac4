// The REST API (docs/api.md) over the store, the dataset library and
// the executor: routes, validation and JSON shapes. Handlers validate and translate; the science is
// the engine's and the SQL the store's. Also GET /metrics and the dashboard's static files.
//
// Every answer to a bad request is a 4xx with {"error": {"code", "message", "field"}}. With a
// token, every route needs "Authorization: Bearer <token>" (401 without it), except the
// health check (open, answering only its status without a token), /metrics with metrics_open and
// every read with public_read; the read token admits GET and HEAD only (403 for the rest). The
// dashboard's static files are open. Bodies are limited (JSON and uploads separately) before they
// are read. The worker routes take the job's lease token instead of the server's
// (api/worker.cc). A mutating request whose Origin is not the server's own is refused (403); no
// answer allows another origin (no CORS headers), and every answer carries the security headers
// (CSP, nosniff, no referrer, no framing). Thread-safe: handlers run on the HTTP server's thread
// pool.
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "api/request_fields.h"
#include "data/dataset_library.h"
#include "http/errors.h"
#include "http/httplib.h"
#include "http/static_files.h"
#include "jobs/job_executor.h"
#include "store/store.h"
#include "telemetry/telemetry.h"

namespace phri::server {

// Compares two secrets in time independent of where the first difference is.
bool same_secret(const std::string& a, const std::string& b);

struct ApiOptions {
  std::string token;                          // empty: no authentication
  std::string read_token;                     // with token: GET and HEAD only; empty: none
  bool public_read = false;                   // with token: reads need none (only changes do)
  bool metrics_open = false;                  // with token: GET /metrics needs none
  size_t max_json_bytes = size_t{1} << 20;    // JSON request bodies
  size_t max_upload_bytes = size_t{1} << 30;  // POST /datasets/import, workers' PUTs
  std::string web_dir;                        // the dashboard; empty or missing: none
  std::string data_dir;                       // downloads never read outside it
  int read_timeout_s = 30;                    // per read, while a request is being received
  int64_t max_queued_jobs = 1000000;          // POST /sweeps gets 429 while this many wait
};

class Api {
 public:
  // Path parameters of a matched route, in template order.
  using Params = std::vector<std::string>;
  using Handler = void (Api::*)(const httplib::Request&, httplib::Response&, const Params&);
  // A handler that reads the body itself, as it arrives (an upload that must not be held in
  // memory).
  using StreamHandler = void (Api::*)(const httplib::Request&, httplib::Response&, const Params&,
                                      const httplib::ContentReader&);

  // Who may use a route when the server has a token: whoever holds it (the read token too for
  // GET; any read with public_read), only the job's worker with its lease token (checked by the
  // handler, api/worker.cc), anyone (the handler answers less without the token), or as
  // kServerToken unless metrics_open.
  enum class Access { kServerToken, kLeaseToken, kOpen, kMetrics };
  // What a request's "Authorization: Bearer" holds: neither token, the read token, the token.
  enum class Grant { kNone, kRead, kFull };
  // Which body limit applies: max_json_bytes or max_upload_bytes.
  enum class Body { kJson, kUpload };

  struct Route {
    const char* method;
    const char* path;  // OpenAPI template: "/api/v1/jobs/{id}", a parameter may carry a suffix
    Handler handler;
    Access access = Access::kServerToken;
    Body body = Body::kJson;
    StreamHandler stream = nullptr;  // instead of handler (POST and PUT routes only)
  };

  Api(Store& store, DatasetLibrary& datasets, JobExecutor& executor, Telemetry& telemetry,
      ApiOptions options);

  // Registers the routes, the body limits, authentication, the error answers and the static
  // files on server.
  void install(httplib::Server& server);

  // Every route, in matching order; the OpenAPI document describes exactly these.
  static const std::vector<Route>& routes();

 private:
  // The route matching method and path (nullptr when none) and its parameters; *path_known
  // tells whether some route has that path under another method.
  const Route* match(const std::string& method, const std::string& path, Params* params,
                     bool* path_known) const;
  // 429 for POST /sweeps while the queue holds options_.max_queued_jobs jobs.
  Refusal queue_full(httplib::Response& res) const;
  // 409 (field dataset_id) for POST /sweeps on a dataset whose files no longer read back whole
  // (DatasetLibrary::damage; the dataset is read to tell, unless its index is at hand); nothing
  // for any other body, which create_sweep then checks.
  Refusal damaged_dataset(const httplib::Request& req);
  // The sweep table's JSON (GET /sweeps/{id}/table), for the table, its CSV and compare, from
  // the chosen checkpoint's test metrics.
  Result<nlohmann::json> table_json(const SweepRecord& sweep,
                                    CheckpointChoice which = CheckpointChoice::kLast);
  // The sweep's jobs with `test` holding the chosen checkpoint's test metrics (for best, none
  // where a job has no best epoch recorded).
  Result<std::vector<JobRecord>> sweep_results(int64_t sweep_id, CheckpointChoice which);
  // The table's baselines (persistence, linear, rank_k, zero, ones on the test split) at the
  // sweep's state_dim, with a rank_k row per other state_dim of its grid; null when unscored.
  nlohmann::json table_baselines(const SweepRecord& sweep);
  // What the request's Authorization header grants (kFull when the server has no token).
  Grant grant(const httplib::Request& req) const;
  // Whether the request may use the route (nullptr: none matched; a mutating request then still
  // needs the token): 401 unauthorized, or 403 insufficient_token for a change with the read token.
  Refusal authorize(const httplib::Request& req, const Route* route) const;
  // Authentication and the body limits of the matched route (nullptr: none matched, the
  // defaults apply). before_body: only what must be refused unread.
  Refusal admit(const httplib::Request& req, const Route* route, bool before_body) const;
  // Bodies up to this many times the JSON limit are read before they are refused.
  static constexpr size_t kDrainFactor = 8;
  // Answers one request; `body` is the unread body of a stream route's request.
  void dispatch(const httplib::Request& req, httplib::Response& res,
                const httplib::ContentReader* body = nullptr);

  // --- /datasets (api/datasets.cc)
  void list_datasets(const httplib::Request&, httplib::Response&, const Params&);
  void create_dataset(const httplib::Request&, httplib::Response&, const Params&);
  void import_dataset(const httplib::Request&, httplib::Response&, const Params&,
                      const httplib::ContentReader& body);
  void get_dataset(const httplib::Request&, httplib::Response&, const Params&);
  void delete_dataset(const httplib::Request&, httplib::Response&, const Params&);
  void list_trajectories(const httplib::Request&, httplib::Response&, const Params&);
  void get_trajectory(const httplib::Request&, httplib::Response&, const Params&);
  void get_trajectory_csv(const httplib::Request&, httplib::Response&, const Params&);
  // --- /datasets/{id}/baselines (api/baselines.cc)
  void dataset_baselines(const httplib::Request&, httplib::Response&, const Params&);
  // --- /sweeps (api/sweeps.cc)
  void create_sweep(const httplib::Request&, httplib::Response&, const Params&);
  void list_sweeps(const httplib::Request&, httplib::Response&, const Params&);
  void get_sweep(const httplib::Request&, httplib::Response&, const Params&);
  void sweep_table(const httplib::Request&, httplib::Response&, const Params&);
  void sweep_curves(const httplib::Request&, httplib::Response&, const Params&);
  void sweep_separability(const httplib::Request&, httplib::Response&, const Params&);
  // --- CSV exports and compare (api/export.cc)
  void sweep_table_csv(const httplib::Request&, httplib::Response&, const Params&);
  void sweep_jobs_csv(const httplib::Request&, httplib::Response&, const Params&);
  void sweep_metrics_csv(const httplib::Request&, httplib::Response&, const Params&);
  void compare(const httplib::Request&, httplib::Response&, const Params&);
  void patch_sweep(const httplib::Request&, httplib::Response&, const Params&);
  void delete_sweep(const httplib::Request&, httplib::Response&, const Params&);
  void sweep_open_loop(const httplib::Request&, httplib::Response&, const Params&);
  void cancel_sweep(const httplib::Request&, httplib::Response&, const Params&);
  // --- /jobs (api/jobs.cc)
  void list_jobs(const httplib::Request&, httplib::Response&, const Params&);
  void get_job(const httplib::Request&, httplib::Response&, const Params&);
  void patch_job(const httplib::Request&, httplib::Response&, const Params&);
  void cancel_job(const httplib::Request&, httplib::Response&, const Params&);
  void retry_job(const httplib::Request&, httplib::Response&, const Params&);
  void job_metrics(const httplib::Request&, httplib::Response&, const Params&);
  void job_metrics_csv(const httplib::Request&, httplib::Response&, const Params&);
  void job_latent(const httplib::Request&, httplib::Response&, const Params&);
  void job_latent_tsv(const httplib::Request&, httplib::Response&, const Params&);
  void job_latent_meta_tsv(const httplib::Request&, httplib::Response&, const Params&);
  void job_checkpoint(const httplib::Request&, httplib::Response&, const Params&);
  void job_open_loop(const httplib::Request&, httplib::Response&, const Params&);
  // --- /worker (api/worker.cc)
  // The job of the path's {id} when the request carries its lease token, or a refusal (401).
  Refusal worker_job(const httplib::Request& req, const Params& p, JobRecord* job) const;
  void worker_start(const httplib::Request&, httplib::Response&, const Params&);
  void worker_dataset(const httplib::Request&, httplib::Response&, const Params&);
  void worker_get_state(const httplib::Request&, httplib::Response&, const Params&);
  // The job of a worker request to a running job: the query empty, the lease token right, the
  // job running (409 otherwise).
  Refusal running_worker_job(const httplib::Request& req, const Params& p, JobRecord* job) const;
  void worker_put_state(const httplib::Request&, httplib::Response&, const Params&,
                        const httplib::ContentReader& body);
  void worker_epoch(const httplib::Request&, httplib::Response&, const Params&);
  void worker_progress(const httplib::Request&, httplib::Response&, const Params&);
  void worker_put_checkpoint(const httplib::Request&, httplib::Response&, const Params&,
                             const httplib::ContentReader& body);
  void worker_put_best_checkpoint(const httplib::Request&, httplib::Response&, const Params&,
                                  const httplib::ContentReader& body);
  // The checkpoint upload of a running job's worker into path_of(data_dir, id) + ".partial",
  // checked to be a safetensors file.
  void put_worker_checkpoint(const httplib::Request&, httplib::Response&, const Params&,
                             const httplib::ContentReader& body,
                             std::string (*path_of)(const std::string&, int64_t));
  void worker_finish(const httplib::Request&, httplib::Response&, const Params&);
  void worker_fail(const httplib::Request&, httplib::Response&, const Params&);
  // --- the rest (api/system.cc)
  void health(const httplib::Request&, httplib::Response&, const Params&);
  void openapi(const httplib::Request&, httplib::Response&, const Params&);
  // GET /api/v1/config/keys (api/config_keys.cc).
  void config_keys(const httplib::Request&, httplib::Response&, const Params&);
  void prometheus(const httplib::Request&, httplib::Response&, const Params&);
  void dataset_frequencies(const httplib::Request&, httplib::Response&, const Params&);
  void reservoir_frequencies(const httplib::Request&, httplib::Response&, const Params&);
  void free_response(const httplib::Request&, httplib::Response&, const Params&);
  void reservoir_memory(const httplib::Request&, httplib::Response&, const Params&);

  Store& store_;
  DatasetLibrary& datasets_;
  JobExecutor& executor_;
  Telemetry& telemetry_;
  const ApiOptions options_;
  const double started_at_;
  const StaticFiles static_files_;
};

}  // namespace phri::server
