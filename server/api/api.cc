#include "api/api.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstring>
#include <memory>

#include "http/reply.h"
#include "http/upload.h"
#include "store/clock.h"

namespace phri::server {
namespace {

using Clock = std::chrono::steady_clock;

bool is_mutating(const std::string& method) {
  return method == "POST" || method == "PUT" || method == "PATCH" || method == "DELETE";
}

// The dashboard needs inline styles (Plotly sets them); nothing else comes from elsewhere.
std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

// A browser names the page's origin in Origin; it is this server's own when its host and port
// are the Host the request was sent to. Without an Origin (curl, scripts) there is no page.
bool same_origin(const httplib::Request& req) {
  if (!req.has_header("Origin")) return true;
  std::string origin = lower(req.get_header_value("Origin"));
  for (const char* scheme : {"http://", "https://"}) {
    const size_t n = std::strlen(scheme);
    if (origin.compare(0, n, scheme) == 0) {
      origin = origin.substr(n);
      const std::string host = lower(req.get_header_value("Host"));
      return !host.empty() && origin == host;
    }
  }
  return false;  // "null" (a sandboxed or file: page) and anything else
}

// httplib 0.11 brotli-compresses the body of every text or JSON answer per request at quality
// 11: about 20 ms for a few hundred bytes, 0.4 MB/s beyond (1.4 s for a 150 kB latent). A body
// handed over as a content provider of known length goes out as it is.
void send_uncompressed(httplib::Response& res) {
  auto body = std::make_shared<std::string>(std::move(res.body));
  res.body.clear();
  const std::string type = res.get_header_value("Content-Type");
  res.headers.erase("Content-Type");
  res.set_content_provider(body->size(), type,
                           [body](size_t offset, size_t length, httplib::DataSink& sink) {
                             // Bytes beyond the body end the answer instead of being read.
                             if (offset > body->size() || length > body->size() - offset) {
                               return false;
                             }
                             return sink.write(body->data() + offset, length);
                           });
}

// httplib answers a Range request to a handler with status 200 and, for a provider body, does
// not check the ranges against the length. A satisfiable set gets 206, any other 416.
void apply_range_status(const httplib::Request& req, httplib::Response& res) {
  const auto total = static_cast<long long>(res.content_length_);
  for (const auto& [first, last] : req.ranges) {
    const bool ok = first == -1 ? last > 0 : first < total && (last == -1 || first <= last);
    if (!ok || last >= total) {
      // Without a body: httplib would cut any body by the same ranges.
      res.content_provider_ = nullptr;
      res.content_length_ = 0;
      res.headers.erase("Content-Type");
      res.headers.erase("Content-Disposition");
      res.status = 416;
      res.set_header("Content-Range", "bytes */" + std::to_string(total));
      return;
    }
  }
  res.status = 206;
}

std::vector<std::string> split_path(const std::string& path) {
  std::vector<std::string> out;
  size_t start = 1;  // after the leading '/'
  if (path.empty() || path[0] != '/') return out;
  for (;;) {
    const size_t slash = path.find('/', start);
    out.push_back(
        path.substr(start, slash == std::string::npos ? std::string::npos : slash - start));
    if (slash == std::string::npos) break;
    start = slash + 1;
  }
  return out;
}

// Matches one path against a template of literal segments and "{name}" segments, which may
// carry a literal suffix ("{index}.csv"). A parameter is never empty.
bool match_template(const std::vector<std::string>& tmpl, const std::vector<std::string>& path,
                    Api::Params* params) {
  if (tmpl.size() != path.size()) return false;
  Api::Params out;
  for (size_t i = 0; i < tmpl.size(); ++i) {
    const std::string& t = tmpl[i];
    const std::string& p = path[i];
    if (t.empty() || t[0] != '{') {
      if (t != p) return false;
      continue;
    }
    const std::string suffix = t.substr(t.find('}') + 1);
    if (p.size() <= suffix.size() || p.compare(p.size() - suffix.size(), suffix.size(), suffix)) {
      return false;
    }
    out.push_back(p.substr(0, p.size() - suffix.size()));
  }
  *params = std::move(out);
  return true;
}

ApiError error_for_status(int status) {
  switch (status) {
    case 404:
      return ApiError::not_found("no such route", "path");
    case 413:
      return {413, "payload_too_large", "the request body is too large", "body"};
    case 414:
      return {414, "uri_too_long", "the request URI is too long", "path"};
    case 416:
      return {416, "range_not_satisfiable", "the requested range is not in the file", "Range"};
    default:
      break;
  }
  if (status >= 500) return {status, "internal", "the server failed to answer", ""};
  return {status, "bad_request", "the request could not be read", ""};
}

}  // namespace

bool same_secret(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (size_t i = 0; i < a.size(); ++i) {
    diff |= static_cast<unsigned char>(a[i] ^ (i < b.size() ? b[i] : 0));
  }
  return diff == 0;
}

Api::Api(Store& store, DatasetLibrary& datasets, JobExecutor& executor, Telemetry& telemetry,
         ApiOptions options)
    : store_(store),
      datasets_(datasets),
      executor_(executor),
      telemetry_(telemetry),
      options_(std::move(options)),
      started_at_(unix_now()),
      static_files_(options_.web_dir) {}

const std::vector<Api::Route>& Api::routes() {
  // Suffixed templates come before the plain ones they would otherwise be taken for.
  static const std::vector<Route> table = {
      {"GET", "/api/v1/health", &Api::health, Access::kOpen},
      {"GET", "/api/v1/openapi.json", &Api::openapi},
      {"GET", "/api/v1/config/keys", &Api::config_keys},
      {"GET", "/api/v1/datasets", &Api::list_datasets},
      {"POST", "/api/v1/datasets", &Api::create_dataset},
      {"POST", "/api/v1/datasets/import", nullptr, Access::kServerToken, Body::kUpload,
       &Api::import_dataset},
      {"GET", "/api/v1/datasets/{id}", &Api::get_dataset},
      {"DELETE", "/api/v1/datasets/{id}", &Api::delete_dataset},
      {"GET", "/api/v1/datasets/{id}/trajectories", &Api::list_trajectories},
      {"GET", "/api/v1/datasets/{id}/trajectories/{index}.csv", &Api::get_trajectory_csv},
      {"GET", "/api/v1/datasets/{id}/trajectories/{index}", &Api::get_trajectory},
      {"GET", "/api/v1/datasets/{id}/baselines", &Api::dataset_baselines},
      {"GET", "/api/v1/datasets/{id}/frequencies", &Api::dataset_frequencies},
      {"GET", "/api/v1/sweeps", &Api::list_sweeps},
      {"POST", "/api/v1/sweeps", &Api::create_sweep},
      {"GET", "/api/v1/sweeps/{id}", &Api::get_sweep},
      {"PATCH", "/api/v1/sweeps/{id}", &Api::patch_sweep},
      {"DELETE", "/api/v1/sweeps/{id}", &Api::delete_sweep},
      {"GET", "/api/v1/sweeps/{id}/table", &Api::sweep_table},
      {"GET", "/api/v1/sweeps/{id}/curves", &Api::sweep_curves},
      {"GET", "/api/v1/sweeps/{id}/separability", &Api::sweep_separability},
      {"GET", "/api/v1/sweeps/{id}/open-loop", &Api::sweep_open_loop},
      {"GET", "/api/v1/sweeps/{id}/table.csv", &Api::sweep_table_csv},
      {"GET", "/api/v1/sweeps/{id}/jobs.csv", &Api::sweep_jobs_csv},
      {"GET", "/api/v1/sweeps/{id}/metrics.csv", &Api::sweep_metrics_csv},
      {"GET", "/api/v1/compare", &Api::compare},
      {"POST", "/api/v1/sweeps/{id}/cancel", &Api::cancel_sweep},
      {"GET", "/api/v1/jobs", &Api::list_jobs},
      {"GET", "/api/v1/jobs/{id}", &Api::get_job},
      {"PATCH", "/api/v1/jobs/{id}", &Api::patch_job},
      {"POST", "/api/v1/jobs/{id}/cancel", &Api::cancel_job},
      {"POST", "/api/v1/jobs/{id}/retry", &Api::retry_job},
      {"GET", "/api/v1/jobs/{id}/metrics", &Api::job_metrics},
      {"GET", "/api/v1/jobs/{id}/metrics.csv", &Api::job_metrics_csv},
      {"GET", "/api/v1/jobs/{id}/latent", &Api::job_latent},
      {"GET", "/api/v1/jobs/{id}/latent.tsv", &Api::job_latent_tsv},
      {"GET", "/api/v1/jobs/{id}/latent-meta.tsv", &Api::job_latent_meta_tsv},
      {"GET", "/api/v1/jobs/{id}/checkpoint", &Api::job_checkpoint},
      {"GET", "/api/v1/jobs/{id}/open-loop", &Api::job_open_loop},
      {"GET", "/api/v1/reservoir/free-response", &Api::free_response},
      {"GET", "/api/v1/reservoir/frequencies", &Api::reservoir_frequencies},
      {"GET", "/api/v1/reservoir/memory", &Api::reservoir_memory},
      {"POST", "/api/v1/worker/jobs/{id}/start", &Api::worker_start, Access::kLeaseToken},
      {"GET", "/api/v1/worker/jobs/{id}/dataset", &Api::worker_dataset, Access::kLeaseToken},
      {"GET", "/api/v1/worker/jobs/{id}/state", &Api::worker_get_state, Access::kLeaseToken},
      {"PUT", "/api/v1/worker/jobs/{id}/state", nullptr, Access::kLeaseToken, Body::kUpload,
       &Api::worker_put_state},
      {"POST", "/api/v1/worker/jobs/{id}/epochs", &Api::worker_epoch, Access::kLeaseToken},
      {"POST", "/api/v1/worker/jobs/{id}/progress", &Api::worker_progress, Access::kLeaseToken},
      {"PUT", "/api/v1/worker/jobs/{id}/checkpoint", nullptr, Access::kLeaseToken, Body::kUpload,
       &Api::worker_put_checkpoint},
      {"PUT", "/api/v1/worker/jobs/{id}/best-checkpoint", nullptr, Access::kLeaseToken,
       Body::kUpload, &Api::worker_put_best_checkpoint},
      {"POST", "/api/v1/worker/jobs/{id}/finish", &Api::worker_finish, Access::kLeaseToken,
       Body::kUpload},
      {"POST", "/api/v1/worker/jobs/{id}/fail", &Api::worker_fail, Access::kLeaseToken},
      {"GET", "/metrics", &Api::prometheus, Access::kMetrics},
  };
  return table;
}

const Api::Route* Api::match(const std::string& method, const std::string& path, Params* params,
                             bool* path_known) const {
  const std::vector<std::string> parts = split_path(path);
  *path_known = false;
  const std::string wanted = method == "HEAD" ? "GET" : method;
  for (const Route& route : routes()) {
    Params p;
    if (!match_template(split_path(route.path), parts, &p)) continue;
    *path_known = true;
    if (wanted == route.method) {
      *params = std::move(p);
      return &route;
    }
  }
  return nullptr;
}

Api::Grant Api::grant(const httplib::Request& req) const {
  if (options_.token.empty()) return Grant::kFull;
  const std::string header = req.get_header_value("Authorization");
  const std::string prefix = "Bearer ";
  if (header.compare(0, prefix.size(), prefix) != 0) return Grant::kNone;
  const std::string given = header.substr(prefix.size());
  if (same_secret(given, options_.token)) return Grant::kFull;
  if (!options_.read_token.empty() && same_secret(given, options_.read_token)) return Grant::kRead;
  return Grant::kNone;
}

Refusal Api::authorize(const httplib::Request& req, const Route* route) const {
  if (options_.token.empty()) return std::nullopt;
  const bool mutating = is_mutating(req.method);
  if (!mutating) {
    // Static files, unknown paths and OPTIONS (route == nullptr) are open; so is what the
    // route's access or the options leave open.
    if (route == nullptr || options_.public_read || route->access == Access::kOpen) {
      return std::nullopt;
    }
    if (route->access == Access::kMetrics && options_.metrics_open) return std::nullopt;
  }
  const Grant g = grant(req);
  if (g == Grant::kFull || (g == Grant::kRead && !mutating)) return std::nullopt;
  if (g == Grant::kRead) {
    return ApiError{403, "insufficient_token",
                    "the read-only token allows GET and HEAD only; " + req.method +
                        " needs the server's token (--token)",
                    "Authorization"};
  }
  return ApiError::unauthorized();
}

Refusal Api::admit(const httplib::Request& req, const Route* route, bool before_body) const {
  const bool upload = route != nullptr && route->body == Body::kUpload;
  const bool lease = route != nullptr && route->access == Access::kLeaseToken;
  const size_t limit = upload ? options_.max_upload_bytes : options_.max_json_bytes;
  // Before the body is read, only bodies too large to read even to refuse them are turned away
  // (the connection is then closed under a client that may still be sending); smaller ones are
  // read so that the client gets a clean answer on a connection it can keep.
  const size_t drain = upload ? limit : kDrainFactor * limit;
  size_t length = 0;
  if (req.has_header("Content-Length")) {
    const std::string text = req.get_header_value("Content-Length");
    char* end = nullptr;
    length = static_cast<size_t>(std::strtoull(text.c_str(), &end, 10));
    if (end == text.c_str() || *end != '\0') {
      return ApiError::bad_request("invalid_argument", "Content-Length is not a number",
                                   "Content-Length");
    }
  }
  if (before_body && length <= drain) return std::nullopt;
  if (is_mutating(req.method) && !same_origin(req)) {
    return ApiError{403, "cross_origin", "requests from another site's pages are refused",
                    "Origin"};
  }
  if (!lease) {
    if (Refusal refusal = authorize(req, route)) return refusal;
  }
  if (std::max(length, req.body.size()) > limit) return ApiError::payload_too_large(limit);
  return std::nullopt;
}

Refusal Api::queue_full(httplib::Response& res) const {
  Result<JobCounts> counts = store_.job_counts();
  if (!counts.ok() || counts->queued < options_.max_queued_jobs) return std::nullopt;
  // About when a slot will have taken some: one job's time is unknown here, a guess suffices.
  res.set_header("Retry-After", "30");
  return ApiError{429, "too_many_queued",
                  std::to_string(counts->queued) + " jobs are queued (the limit is " +
                      std::to_string(options_.max_queued_jobs) + "); retry later",
                  ""};
}

void Api::dispatch(const httplib::Request& req, httplib::Response& res,
                   const httplib::ContentReader* body) {
  const Clock::time_point start = Clock::now();
  Params params;
  bool path_known = false;
  const Route* route = match(req.method, req.path, &params, &path_known);
  std::string label = route ? route->path : "unmatched";
  const bool read = req.method == "GET" || req.method == "HEAD";
  bool body_taken = false;  // by a stream route's handler
  if (Refusal refusal = admit(req, route, /*before_body=*/false)) {
    write_error(res, *refusal);
  } else if (route == nullptr && !path_known && read && static_files_.serve(req, res)) {
    label = "static";
  } else if (route == nullptr && path_known) {
    std::string allow;
    for (const Route& r : routes()) {
      Params p;
      if (match_template(split_path(r.path), split_path(req.path), &p)) {
        allow += (allow.empty() ? "" : ", ") + std::string(r.method);
      }
    }
    res.set_header("Allow", allow);
    if (req.method == "OPTIONS") {
      // A CORS preflight gets no Access-Control-Allow-* header: no other origin is allowed.
      res.status = 204;
    } else {
      write_error(res, {405, "method_not_allowed",
                        req.method + " is not allowed here (allowed: " + allow + ")", "method"});
    }
  } else if (route == nullptr && req.method == "OPTIONS" && static_files_.resolve(req.path)) {
    res.set_header("Allow", "GET, HEAD");
    res.status = 204;
    label = "static";
  } else if (route == nullptr) {
    write_error(res, ApiError::not_found("no route " + req.method + " " + req.path, "path"));
  } else if (Refusal full = route->handler == &Api::create_sweep ? queue_full(res) : std::nullopt) {
    write_error(res, *full);
  } else if (Refusal damaged =
                 route->handler == &Api::create_sweep ? damaged_dataset(req) : std::nullopt) {
    write_error(res, *damaged);
  } else {
    try {
      if (route->stream != nullptr) {
        body_taken = true;
        (this->*(route->stream))(req, res, params, body != nullptr ? *body : empty_body());
      } else {
        (this->*(route->handler))(req, res, params);
      }
    } catch (const std::exception& e) {
      write_error(res, {500, "internal", std::string("the server failed: ") + e.what(), ""});
      if (body_taken) res.set_header("Connection", "close");  // its body may be partly unread
    }
  }
  // A body no handler read is read now, so that the connection can carry the next request.
  if (body != nullptr && !body_taken) discard_body(*body);
  if (res.status < 0) res.status = 200;
  if (!res.body.empty() && (req.ranges.empty() || res.status == 200)) send_uncompressed(res);
  if (!req.ranges.empty() && res.status == 200 && res.content_provider_) {
    apply_range_status(req, res);
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  telemetry_.observe_request(label, req.method, res.status, seconds);
}

namespace {

// A route's path template as the regular expression httplib matches a whole path with.
std::string httplib_pattern(const std::string& path) {
  std::string out;
  for (size_t i = 0; i < path.size(); ++i) {
    if (path[i] == '{') {
      out += "[^/]+";
      i = path.find('}', i);
    } else {
      if (path[i] == '.') out += '\\';
      out += path[i];
    }
  }
  return out;
}

}  // namespace

void Api::install(httplib::Server& server) {
  server.set_payload_max_length(std::max(options_.max_upload_bytes, options_.max_json_bytes));
  server.set_read_timeout(options_.read_timeout_s, 0);
  // httplib sends the headers and the body in separate writes; with Nagle's algorithm the body
  // then waits for the client's delayed ACK of the headers, 40 ms on Linux.
  server.set_tcp_nodelay(true);
  server.set_write_timeout(120, 0);
  server.set_default_headers(security_headers());
  server.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    Params params;
    bool known = false;
    const Route* route = match(req.method, req.path, &params, &known);
    Refusal refusal = admit(req, route, /*before_body=*/true);
    if (!refusal) return httplib::Server::HandlerResponse::Unhandled;
    write_error(res, *refusal);
    send_uncompressed(res);
    // The body is left unread: the connection cannot carry another request.
    res.set_header("Connection", "close");
    telemetry_.observe_request(route ? route->path : "unmatched", req.method, res.status, 0.0);
    return httplib::Server::HandlerResponse::Handled;
  });
  server.set_error_handler(
      httplib::Server::HandlerWithResponse([](const httplib::Request&, httplib::Response& res) {
        // Answers written by a route keep their body; httplib's own (a body over the limit, an
        // unreadable request) get the API's error shape. A 416 for a range beyond the file
        // (apply_range_status) stays bodiless: httplib would cut an added body by the very
        // ranges that were refused.
        if (!res.body.empty() || res.content_provider_ || res.has_header("Content-Range")) {
          return httplib::Server::HandlerResponse::Unhandled;
        }
        write_error(res, error_for_status(res.status));
        send_uncompressed(res);
        return httplib::Server::HandlerResponse::Handled;
      }));
  server.set_exception_handler(
      [](const httplib::Request&, httplib::Response& res, std::exception_ptr) {
        write_error(res, {500, "internal", "the server failed to answer", ""});
      });
  const auto handler = [this](const httplib::Request& req, httplib::Response& res) {
    dispatch(req, res);
  };
  // A stream route's body is left to its handler; without a body it comes to `handler`.
  const auto stream = [this](const httplib::Request& req, httplib::Response& res,
                             const httplib::ContentReader& body) { dispatch(req, res, &body); };
  for (const Route& route : routes()) {
    if (route.stream == nullptr) continue;
    const std::string pattern = httplib_pattern(route.path);
    if (std::string(route.method) == "PUT") {
      server.Put(pattern, stream);
    } else {
      server.Post(pattern, stream);
    }
  }
  server.Get(".*", handler);
  server.Post(".*", handler);
  server.Put(".*", handler);
  server.Patch(".*", handler);
  server.Delete(".*", handler);
  server.Options(".*", handler);
}

}  // namespace phri::server
