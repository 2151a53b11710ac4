#include "api/openapi.h"

#include <cctype>
#include <map>

#include "api/openapi_schemas.h"

namespace phri::server {
namespace {

using nlohmann::json;
using openapi::answer;
using openapi::array_of;
using openapi::error_answer;
using openapi::idempotency_key;
using openapi::integer;
using openapi::json_body;
using openapi::knob;
using openapi::list_of;
using openapi::nullable;
using openapi::number;
using openapi::object;
using openapi::paging;
using openapi::path_param;
using openapi::query_param;
using openapi::ref;
using openapi::schemas;
using openapi::state_enum;
using openapi::string;

// Per route: summary, parameters, request body, success status and content.
struct Operation {
  std::string summary;
  json parameters = json::array();
  json request = nullptr;  // the requestBody content map
  int status = 200;
  std::string description = "OK";
  json content = nullptr;
  std::vector<int> errors = {400, 404};
};

std::map<std::string, Operation> operations() {
  const json id = path_param("id", "the resource's id");
  const json none = json::array();
  std::map<std::string, Operation> ops;
  ops["GET /api/v1/health"] = {"Liveness and version",   none, nullptr, 200, "OK",
                               json_body(ref("Health")), {}};
  ops["GET /api/v1/openapi.json"] = {
      "This document", none, nullptr, 200, "OK", json_body({{"type", "object"}}), {}};
  ops["GET /api/v1/config/keys"] = {
      "The config keys (docs/model.md#config-keys-and-presets): meaning, kind, the paper "
      "preset's default and the allowed range",
      none,
      nullptr,
      200,
      "OK",
      json_body(list_of("ConfigKey")),
      {400}};
  ops["GET /api/v1/datasets"] = {
      "List datasets", paging(), nullptr, 200, "OK", json_body(list_of("Dataset")), {400}};
  ops["POST /api/v1/datasets"] = {
      "Simulate a dataset (docs/simulator.md)",
      json::array({idempotency_key("a retried POST with the same key returns the same dataset")}),
      json_body(ref("DatasetCreate")),
      201,
      "Created (or replayed, with Idempotent-Replayed: true)",
      json_body(ref("Dataset")),
      {400, 401, 409, 413, 507}};
  ops["POST /api/v1/datasets/import"] = {
      "Import a dataset folder (docs/formats.md#dataset-folder) sent as a .tar.gz body",
      json::array({query_param("name", string(), "the dataset's name (default: the manifest's)"),
                   idempotency_key("a retried upload of the same bytes and name with the same "
                                   "key returns the same dataset")}),
      {{"application/gzip", {{"schema", {{"type", "string"}, {"format", "binary"}}}}}},
      201,
      "Created (or replayed, with Idempotent-Replayed: true)",
      json_body(ref("Dataset")),
      {400, 401, 409, 413, 415, 507}};
  ops["GET /api/v1/datasets/{id}"] = {"One dataset", json::array({id}),        nullptr, 200,
                                      "OK",          json_body(ref("Dataset"))};
  ops["DELETE /api/v1/datasets/{id}"] = {
      "Delete a dataset no sweep uses, with its folder (409 naming the sweeps that use it)",
      json::array({id}),
      nullptr,
      200,
      "Deleted",
      json_body(object({{"deleted", object({{"dataset", integer()}})}})),
      {401, 404, 409}};
  json with_paging = paging();
  with_paging.insert(with_paging.begin(), id);
  ops["GET /api/v1/datasets/{id}/trajectories"] = {
      "The dataset's trajectories (409: its files were found damaged)",
      with_paging,
      nullptr,
      200,
      "OK",
      json_body(list_of("TrajectorySummary")),
      {400, 404, 409}};
  const json traj = json::array({id, path_param("index", "the trajectory's index, from 0")});
  ops["GET /api/v1/datasets/{id}/trajectories/{index}"] = {
      "One trajectory in raw units", traj,           nullptr, 200, "OK",
      json_body(ref("Trajectory")),  {400, 404, 409}};
  ops["GET /api/v1/datasets/{id}/trajectories/{index}.csv"] = {
      "The trajectory's CSV file as imported or simulated",
      traj,
      nullptr,
      200,
      "OK",
      {{"text/csv", {{"schema", string()}}}},
      {400, 404, 409}};
  const json mse = nullable(number());
  const json baseline_split = object(
      {{"obs_mse", object({{"persistence", mse}, {"linear", mse}, {"rank_k", mse}})},
       {"action_mse", object({{"zero", mse}, {"ones", mse}, {"linear", mse}})},
       {"open_loop_obs_mse", object({{"persistence", array_of(mse)}, {"linear", array_of(mse)}})}});
  const json stat_range =
      object({{"mean", number()}, {"std", number()}, {"min", number()}, {"max", number()}});
  ops["GET /api/v1/datasets/{id}/frequencies"] = {
      "The active wrist's dominant frequency per motion and speed (mean, std, min, max in Hz)",
      json::array({id}),
      nullptr,
      200,
      "OK",
      json_body(object({{"dataset_id", integer()},
                        {"dt", number()},
                        {"groups", array_of(object({{"motion", string()},
                                                    {"speed", string()},
                                                    {"trajectories", integer()},
                                                    {"frequency_hz", stat_range}}))}})),
      {404, 409}};
  ops["GET /api/v1/datasets/{id}/baselines"] = {
      "What trivial predictors score on the val and test splits, in normalized units (null: "
      "nothing to score); computed once per state_dim",
      json::array(
          {id, query_param("state_dim",
                           {{"type", "integer"}, {"minimum", 1}, {"maximum", 32}, {"default", 3}},
                           "k of the rank-k baseline (the model's state_dim)")}),
      nullptr,
      200,
      "OK",
      json_body(object({{"state_dim", integer()},
                        {"horizon", integer()},
                        {"stride", integer()},
                        {"val", baseline_split},
                        {"test", baseline_split}})),
      {400, 404, 409}};
  ops["GET /api/v1/sweeps"] = {
      "List sweeps", paging(), nullptr, 200, "OK", json_body(list_of("Sweep")), {400}};
  ops["GET /api/v1/sweeps"].parameters.push_back(
      query_param("state", state_enum(), "only sweeps in this state"));
  ops["GET /api/v1/sweeps"].parameters.push_back(
      query_param("tag", string(), "only sweeps with this tag"));
  ops["GET /api/v1/sweeps"].parameters.push_back(
      query_param("order", {{"type", "string"}, {"enum", {"asc", "desc"}}, {"default", "asc"}},
                  "by id: asc oldest first, desc newest first"));
  ops["POST /api/v1/sweeps"] = {
      "Create a sweep: one job per condition × grid point × seed",
      json::array({idempotency_key("a retried POST with the same key returns the same sweep")}),
      json_body(ref("SweepCreate")),
      201,
      "Created (or replayed, with Idempotent-Replayed: true)",
      json_body(ref("Sweep")),
      {400, 401, 404, 409, 413}};
  ops["GET /api/v1/sweeps/{id}"] = {"One sweep with counts, progress and ETA",
                                    json::array({id}),
                                    nullptr,
                                    200,
                                    "OK",
                                    json_body(ref("Sweep"))};
  ops["PATCH /api/v1/sweeps/{id}"] = {
      "Set a sweep's name, notes and tags (up to 32 tags of 1 to 32 letters, digits, . _ : -)",
      json::array({id}),
      json_body(object({{"name", string()}, {"notes", string()}, {"tags", array_of(string())}})),
      200,
      "The sweep",
      json_body(ref("Sweep")),
      {400, 401, 404}};
  ops["DELETE /api/v1/sweeps/{id}"] = {
      "Delete a sweep whose jobs have all finished, with everything recorded about them",
      json::array({id}),
      nullptr,
      200,
      "Deleted",
      json_body(object({{"deleted", object({{"sweep", integer()}, {"jobs", integer()}})}})),
      {401, 404, 409}};
  const json checkpoint = query_param(
      "checkpoint", {{"type", "string"}, {"enum", {"last", "best"}}, {"default", "last"}},
      "test metrics of the last epoch's model or of the best validation epoch's");
  ops["GET /api/v1/sweeps/{id}/table"] = {
      "Table exp_test over the succeeded jobs (docs/statistics.md)",
      json::array({id, checkpoint}),
      nullptr,
      200,
      "OK",
      json_body(ref("Table"))};
  ops["GET /api/v1/sweeps/{id}/curves"] = {"Validation curves per condition, mean ± std",
                                           json::array({id}),
                                           nullptr,
                                           200,
                                           "OK",
                                           json_body(ref("Curves"))};
  const json csv = {{"text/csv", {{"schema", string()}}}};
  ops["GET /api/v1/sweeps/{id}/table.csv"] = {
      "The table as CSV: a row per condition and grid point (a column per grid key), per metric "
      "mean, median, std, p and HL shift",
      json::array({id, checkpoint}),
      nullptr,
      200,
      "OK",
      csv,
      {404}};
  ops["GET /api/v1/sweeps/{id}/jobs.csv"] = {
      "A row per job: id, condition, seed, grid keys, state, every test metric, seconds",
      json::array({id}),
      nullptr,
      200,
      "OK",
      csv,
      {404}};
  ops["GET /api/v1/sweeps/{id}/metrics.csv"] = {
      "Every metric in long form: job_id, condition, seed, grid keys, epoch, split, metric, value",
      json::array({id}),
      nullptr,
      200,
      "OK",
      csv,
      {404}};
  ops["GET /api/v1/compare"] = {
      "The tables of 2 to 10 sweeps side by side",
      json::array({query_param("sweeps", string(), "comma-separated sweep ids (2 to 10)")}),
      nullptr,
      200,
      "OK",
      json_body(object({{"sweeps", array_of(object({{"id", integer()},
                                                    {"name", string()},
                                                    {"preset", string()},
                                                    {"grid", {{"type", "object"}}},
                                                    {"table", ref("Table")}}))}})),
      {400, 404}};
  ops["GET /api/v1/sweeps/{id}/open-loop"] = {
      "Test open-loop error against the horizon per condition, mean ± std over seeds",
      json::array({id, checkpoint}),
      nullptr,
      200,
      "OK",
      json_body(ref("OpenLoopCurves"))};
  ops["GET /api/v1/sweeps/{id}/separability"] = {
      "Silhouette by condition and k-NN accuracy of motion, arm and speed, per point and per "
      "trajectory",
      json::array({id}),
      nullptr,
      200,
      "OK",
      json_body(ref("Separability"))};
  ops["POST /api/v1/sweeps/{id}/cancel"] = {
      "Cancel every job not finished", json::array({id}), nullptr, 200, "OK",
      json_body(ref("Sweep")),         {401, 404}};
  json jobs_params = paging();
  jobs_params.push_back(query_param("sweep_id", integer(), "only this sweep's jobs"));
  jobs_params.push_back(query_param("state", state_enum(), "only jobs in this state"));
  jobs_params.push_back(query_param("tag", string(), "only jobs with this tag"));
  jobs_params.push_back(
      query_param("order", {{"type", "string"}, {"enum", {"asc", "desc"}}, {"default", "asc"}},
                  "by id: asc oldest first, desc newest first"));
  ops["GET /api/v1/jobs"] = {
      "List jobs", jobs_params, nullptr, 200, "OK", json_body(list_of("Job")), {400, 404}};
  ops["GET /api/v1/jobs/{id}"] = {"One job", json::array({id}),    nullptr, 200,
                                  "OK",      json_body(ref("Job"))};
  ops["PATCH /api/v1/jobs/{id}"] = {
      "Set a job's name, notes and tags (up to 32 tags of 1 to 32 letters, digits, . _ : -)",
      json::array({id}),
      json_body(object({{"name", string()}, {"notes", string()}, {"tags", array_of(string())}})),
      200,
      "The job",
      json_body(ref("Job")),
      {400, 401, 404}};
  ops["POST /api/v1/jobs/{id}/cancel"] = {"Cancel a job; a running one stops within a second",
                                          json::array({id}),
                                          nullptr,
                                          200,
                                          "OK",
                                          json_body(ref("Job")),
                                          {401, 404, 409}};
  ops["POST /api/v1/jobs/{id}/retry"] = {"Queue a failed or cancelled job again from scratch",
                                         json::array({id}),
                                         nullptr,
                                         200,
                                         "OK",
                                         json_body(ref("Job")),
                                         {401, 404, 409}};
  ops["GET /api/v1/jobs/{id}/metrics"] = {"Per-epoch metrics and test metrics",
                                          json::array({id}),
                                          nullptr,
                                          200,
                                          "OK",
                                          json_body(ref("Metrics"))};
  ops["GET /api/v1/jobs/{id}/metrics.csv"] = {"Per-epoch metrics as CSV",
                                              json::array({id}),
                                              nullptr,
                                              200,
                                              "OK",
                                              {{"text/csv", {{"schema", string()}}}}};
  const json split = query_param(
      "split", {{"type", "string"}, {"enum", {"train", "val", "test", "all"}}, {"default", "test"}},
      "which trajectories");
  ops["GET /api/v1/jobs/{id}/latent"] = {"Latent trajectories μ_q of a succeeded job",
                                         json::array({id, split}),
                                         nullptr,
                                         200,
                                         "OK",
                                         json_body(ref("Latent")),
                                         {400, 404, 409}};
  ops["GET /api/v1/jobs/{id}/latent.tsv"] = {
      "TensorBoard projector vectors",
      json::array({id, split}),
      nullptr,
      200,
      "OK",
      {{"text/tab-separated-values", {{"schema", string()}}}},
      {400, 404, 409}};
  ops["GET /api/v1/jobs/{id}/latent-meta.tsv"] = {
      "TensorBoard projector metadata (with a header row)",
      json::array({id, split}),
      nullptr,
      200,
      "OK",
      {{"text/tab-separated-values", {{"schema", string()}}}},
      {400, 404, 409}};
  ops["GET /api/v1/jobs/{id}/checkpoint"] = {
      "The safetensors checkpoint (docs/formats.md#model-checkpoint) of the last epoch or the "
      "best validation epoch, with ETag",
      json::array({id, checkpoint}),
      nullptr,
      200,
      "OK",
      {{"application/octet-stream", {{"schema", {{"type", "string"}, {"format", "binary"}}}}}},
      {404, 409, 410}};
  ops["GET /api/v1/jobs/{id}/open-loop"] = {
      "One trajectory predicted open-loop from a start by the job's final model (raw units)",
      json::array(
          {id,
           query_param("trajectory", {{"type", "integer"}, {"minimum", 0}},
                       "dataset index of the trajectory (required)"),
           query_param("start", {{"type", "integer"}, {"minimum", 0}, {"default", 30}},
                       "the step t0 whose observation is the last one read"),
           query_param("horizon",
                       {{"type", "integer"}, {"minimum", 1}, {"maximum", 300}, {"default", 30}},
                       "steps predicted"),
           query_param(
               "kind",
               {{"type", "string"}, {"enum", {"memory", "dynamics"}}, {"default", "memory"}},
               "memory: s_t from the reservoirs' prior; dynamics: fed back")}),
      nullptr,
      200,
      "OK",
      json_body(object({{"trajectory", integer()},
                        {"start", integer()},
                        {"horizon", integer()},
                        {"kind", string()},
                        {"observed", array_of(array_of(number()))},
                        {"predicted", array_of(array_of(number()))},
                        {"mse", array_of(number())}})),
      {400, 404, 409, 410}};
  ops["GET /api/v1/reservoir/free-response"] = {
      "Reservoir free response (docs/model.md#free-response)",
      json::array(
          {query_param("kind", {{"type", "string"}, {"enum", {"crc", "rc"}}, {"default", "crc"}},
                       "complex or real reservoir"),
           query_param("n",
                       {{"type", "integer"}, {"minimum", 1}, {"maximum", 2000}, {"default", 1000}},
                       "neurons"),
           query_param("inputs",
                       {{"type", "integer"}, {"minimum", 1}, {"maximum", 64}, {"default", 3}},
                       "input dimension"),
           query_param("seed", {{"type", "integer"}, {"minimum", 0}, {"default", 0}}, "seed"),
           query_param("sample",
                       {{"type", "integer"}, {"minimum", 1}, {"maximum", 256}, {"default", 32}},
                       "neurons whose traces are returned (evenly spaced)"),
           knob("rc_radius", "spectral radius of w_rc"), knob("rc_leak", "largest leak magnitude"),
           knob("rc_phase", "fraction of CRC's leak phase bound")}),
      nullptr,
      200,
      "OK",
      json_body(ref("FreeResponse")),
      {400}};
  ops["GET /api/v1/reservoir/memory"] = {
      "Memory capacity, echo-state test and linearized radius of a one-input reservoir "
      "(docs/reservoir-memory.md)",
      json::array(
          {query_param("kind", {{"type", "string"}, {"enum", {"crc", "rc"}}, {"default", "crc"}},
                       "complex or real reservoir"),
           query_param("n",
                       {{"type", "integer"}, {"minimum", 1}, {"maximum", 1000}, {"default", 1000}},
                       "neurons"),
           query_param("seed", {{"type", "integer"}, {"minimum", 0}, {"default", 0}}, "seed"),
           knob("rc_radius", "spectral radius of w_rc"), knob("rc_leak", "largest leak magnitude"),
           knob("rc_phase", "fraction of CRC's leak phase bound")}),
      nullptr,
      200,
      "OK",
      json_body(ref("ReservoirMemory")),
      {400}};
  json histogram = object({{"edges", array_of(number())}, {"counts", array_of(integer())}});
  ops["GET /api/v1/reservoir/frequencies"] = {
      "Natural frequencies (Hz) and decays per step of a reservoir's neurons, as histograms",
      json::array(
          {query_param("kind", {{"type", "string"}, {"enum", {"crc", "rc"}}, {"default", "crc"}},
                       "complex or real reservoir"),
           query_param("n",
                       {{"type", "integer"}, {"minimum", 1}, {"maximum", 2000}, {"default", 1000}},
                       "neurons"),
           query_param("inputs",
                       {{"type", "integer"}, {"minimum", 1}, {"maximum", 64}, {"default", 3}},
                       "input dimension"),
           query_param("seed", {{"type", "integer"}, {"minimum", 0}, {"default", 0}}, "seed"),
           knob("rc_radius", "spectral radius of w_rc"), knob("rc_leak", "largest leak magnitude"),
           knob("rc_phase", "fraction of CRC's leak phase bound"),
           query_param("dt", {{"type", "number"}, {"default", 1.0 / 30.0}},
                       "seconds per step, for Hz"),
           query_param("bins",
                       {{"type", "integer"}, {"minimum", 1}, {"maximum", 1000}, {"default", 60}},
                       "histogram bins")}),
      nullptr,
      200,
      "OK",
      json_body(object({{"kind", string()},
                        {"n", integer()},
                        {"dt", number()},
                        {"frequency_hz", histogram},
                        {"decay", histogram},
                        {"neurons", object({{"frequency_hz", array_of(number())},
                                            {"decay", array_of(number())}})}})),
      {400}};
  // The worker routes (api/worker.cc): the job's lease token, not the server's.
  const json binary = {
      {"application/octet-stream", {{"schema", {{"type", "string"}, {"format", "binary"}}}}}};
  const json report = json_body({{"type", "object"}});
  const std::vector<int> worker_errors = {400, 401, 404, 409, 413};
  ops["POST /api/v1/worker/jobs/{id}/start"] = {
      "Worker: begin the leased job (queued → running); its config, condition and seed",
      json::array({id}),
      nullptr,
      200,
      "OK",
      json_body(ref("Job")),
      worker_errors};
  ops["GET /api/v1/worker/jobs/{id}/dataset"] = {
      "Worker: the job's dataset folder as a tar archive",
      json::array({id}),
      nullptr,
      200,
      "OK",
      {{"application/x-tar", {{"schema", {{"type", "string"}, {"format", "binary"}}}}}},
      {401, 404}};
  ops["GET /api/v1/worker/jobs/{id}/state"] = {"Worker: the last resume state sent, if any",
                                               json::array({id}),
                                               nullptr,
                                               200,
                                               "OK",
                                               binary,
                                               {401, 404}};
  ops["PUT /api/v1/worker/jobs/{id}/state"] = {
      "Worker: replace the resume state (checked before it is kept)",
      json::array({id}),
      binary,
      204,
      "Stored",
      nullptr,
      worker_errors};
  ops["POST /api/v1/worker/jobs/{id}/epochs"] = {
      "Worker: one epoch's record and progress (a repeated epoch replaces itself)",
      json::array({id}),
      report,
      200,
      "Whether to stop",
      report,
      worker_errors};
  ops["POST /api/v1/worker/jobs/{id}/progress"] = {
      "Worker: progress and sample-steps trained since the last report",
      json::array({id}),
      report,
      200,
      "Whether to stop",
      report,
      worker_errors};
  ops["PUT /api/v1/worker/jobs/{id}/checkpoint"] = {
      "Worker: the final checkpoint (safetensors, checked before it is kept)",
      json::array({id}),
      binary,
      204,
      "Stored",
      nullptr,
      worker_errors};
  ops["PUT /api/v1/worker/jobs/{id}/best-checkpoint"] = {
      "Worker: the best epoch's checkpoint (safetensors, checked before it is kept), before the "
      "result",
      json::array({id}),
      binary,
      204,
      "Stored",
      nullptr,
      worker_errors};
  ops["POST /api/v1/worker/jobs/{id}/finish"] = {
      "Worker: test metrics, latents and provenance; the job succeeds (a repeat answers the same)",
      json::array({id}),
      report,
      200,
      "OK",
      json_body(ref("Job")),
      worker_errors};
  ops["POST /api/v1/worker/jobs/{id}/fail"] = {
      "Worker: the job failed, with the reason and its provenance",
      json::array({id}),
      json_body({{"type", "object"}}),
      200,
      "OK",
      json_body(ref("Job")),
      worker_errors};
  ops["GET /metrics"] = {"Prometheus metrics (text format 0.0.4)", none, nullptr, 200, "OK",
                         {{"text/plain", {{"schema", string()}}}}, {}};
  return ops;
}

}  // namespace

json openapi_document(const std::vector<std::pair<std::string, std::string>>& routes,
                      const std::string& version) {
  const std::map<std::string, Operation> ops = operations();
  json paths = json::object();
  for (const auto& [method, path] : routes) {
    auto it = ops.find(method + " " + path);
    Operation op = it != ops.end() ? it->second : Operation{method + " " + path};
    json o = {{"summary", op.summary}, {"operationId", method + " " + path}};
    if (!op.parameters.empty()) o["parameters"] = op.parameters;
    if (!op.request.is_null()) o["requestBody"] = {{"required", true}, {"content", op.request}};
    o["responses"][std::to_string(op.status)] = answer(op.description, op.content);
    for (int e : op.errors) {
      static const std::map<int, std::string> why = {
          {400, "bad input (malformed JSON, unknown field, wrong type, out of range)"},
          {401, "missing or wrong bearer token"},
          {404, "unknown id or route"},
          {409, "not allowed in the resource's state"},
          {413, "body over the size limit"},
          {415, "unsupported Content-Type"},
          {410,
           "a stored file the answer needs is gone (missing_file) or no longer matches the "
           "digest recorded when it was written (corrupt_file)"},
          {500, "a fault of the server"},
          {507, "the server's disk is full (insufficient_storage); nothing was stored"}};
      o["responses"][std::to_string(e)] = error_answer(why.at(e));
    }
    std::string lower = method;
    for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    paths[path][lower] = o;
  }
  return {{"openapi", "3.0.3"},
          {"info",
           {{"title", "phri experiment server"},
            {"version", version},
            {"description",
             "Datasets, sweeps and jobs of the ±D ±A ±C ablation. Errors are "
             "{\"error\": {\"code\", \"message\", \"field\"}} with a 4xx status. With a token, "
             "every request but GET /api/v1/health needs Authorization: Bearer <token>, reads "
             "included (unless --public-read); the read-only token allows GET and HEAD."}}},
          {"paths", paths},
          {"components",
           {{"schemas", schemas()},
            {"securitySchemes", {{"bearer", {{"type", "http"}, {"scheme", "bearer"}}}}}}}};
}

}  // namespace phri::server
