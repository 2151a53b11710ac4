// GET /api/v1/health (its status alone without a token, when reads need one), GET
// /api/v1/openapi.json and GET /metrics.
#include "api/api.h"
#include "api/json_shapes.h"
#include "api/openapi.h"
#include "api/request_fields.h"
#include "http/reply.h"
#include "store/clock.h"

namespace phri::server {

using nlohmann::json;

void Api::health(const httplib::Request& req, httplib::Response& res, const Params&) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  Result<JobCounts> counts = store_.job_counts();
  Result<std::vector<int>> schema = store_.schema_versions();
  // Without a token (when reads need one) only whether the server is up.
  if (!options_.public_read && grant(req) == Grant::kNone) {
    const bool up = counts.ok() && schema.ok();
    write_json(res, up ? 200 : 503, {{"status", up ? "ok" : "unavailable"}});
    return;
  }
  if (!counts.ok() || !schema.ok()) {
    write_json(res, 503,
               {{"status", "unavailable"},
                {"version", PHRI_VERSION},
                {"error", (!counts.ok() ? counts.status() : schema.status()).message()}});
    return;
  }
  write_json(res, 200,
             {{"status", "ok"},
              {"version", PHRI_VERSION},
              {"uptime_seconds", unix_now() - started_at_},
              {"schema_version", schema->empty() ? 0 : schema->back()},
              {"auth", !options_.token.empty()},
              {"executor",
               {{"kind", executor_.kind()},
                {"slots", executor_.slots()},
                {"busy", executor_.busy_slots()}}},
              {"jobs", to_json(*counts)}});
}

void Api::openapi(const httplib::Request& req, httplib::Response& res, const Params&) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  std::vector<std::pair<std::string, std::string>> list;
  for (const Route& r : routes()) list.emplace_back(r.method, r.path);
  write_json(res, 200, openapi_document(list, PHRI_VERSION));
}

void Api::prometheus(const httplib::Request& req, httplib::Response& res, const Params&) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  Result<JobCounts> counts = store_.job_counts();
  if (!counts.ok()) return write_error(res, ApiError::from(counts.status()));
  Telemetry::Gauges gauges;
  gauges.jobs = *counts;
  gauges.slots = executor_.slots();
  gauges.busy_slots = executor_.busy_slots();
  res.status = 200;
  res.set_content(telemetry_.render(gauges), "text/plain; version=0.0.4; charset=utf-8");
}

}  // namespace phri::server
