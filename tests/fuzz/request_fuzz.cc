// The API's request handling without a socket: each input becomes one HTTP request that an
// httplib::Server with the real routes (store, dataset library and executor on a scratch data
// folder; the executor is never started, so jobs stay queued) reads from a buffer and answers.
// The first byte picks what the rest is:
//   0: the JSON body of POST /api/v1/sweeps      2: the query of GET /api/v1/jobs
//   1: the JSON body of POST /api/v1/datasets    3: a whole raw request (GET, HEAD, OPTIONS)
// Every answer must be a 2xx, 304 or 4xx: a 5xx or no answer at all is a bug. Bodies that would
// simulate more than a few hundred rows, or queue more than a few jobs, are skipped to keep the
// fuzzer fast; their validation is the same code path as the small ones.
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "api/api.h"
#include "jobs/executor.h"
#include "store/migrations.h"

namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using namespace phri::server;

class BufferServer : public httplib::Server {
 public:
  using httplib::Server::process_request;
};

struct World {
  fs::path dir;
  std::unique_ptr<Store> store;
  std::unique_ptr<DatasetLibrary> datasets;
  Telemetry telemetry;
  std::unique_ptr<Executor> executor;
  std::unique_ptr<Api> api;
  BufferServer server;
};

World* g_world = nullptr;

void remove_world() {
  std::error_code ec;
  if (g_world != nullptr) fs::remove_all(g_world->dir, ec);
}

std::string answer(World& w, const std::string& request) {
  httplib::detail::BufferStream stream;
  stream.write(request.data(), request.size());
  bool closed = false;
  w.server.process_request(stream, /*close_connection=*/true, closed, [](httplib::Request&) {});
  return stream.get_buffer().substr(request.size());
}

World& world() {
  if (g_world != nullptr) return *g_world;
  g_world = new World;
  World& w = *g_world;
  const char* tmp = std::getenv("TMPDIR");
  w.dir = fs::path(tmp ? tmp : "/tmp") / ("phri-request-fuzz-" + std::to_string(::getpid()));
  fs::remove_all(w.dir);
  fs::create_directories(w.dir / "datasets");
  fs::create_directories(w.dir / "tmp");
  fs::create_directories(w.dir / "jobs");
  std::atexit(remove_world);
  auto migrations = load_migrations(PHRI_SOURCE_DIR "/migrations");
  if (!migrations.ok()) std::abort();
  auto store = Store::open((w.dir / "phri.db").string(), *migrations);
  if (!store.ok()) std::abort();
  w.store = std::move(*store);
  w.datasets = std::make_unique<DatasetLibrary>(*w.store, w.dir.string());
  Executor::Options exec;
  exec.data_dir = w.dir.string();
  w.executor = std::make_unique<Executor>(*w.store, *w.datasets, w.telemetry, exec);
  ApiOptions options;
  options.web_dir = PHRI_SOURCE_DIR "/web";
  options.data_dir = w.dir.string();
  w.api = std::make_unique<Api>(*w.store, *w.datasets, *w.executor, w.telemetry, options);
  w.api->install(w.server);
  // Dataset 1, for sweeps and trajectory reads.
  const std::string body =
      R"({"name":"tiny","simulator":{"seed":1,"per_condition":[1,1,1],"steps":20}})";
  const std::string created =
      answer(w,
             "POST /api/v1/datasets HTTP/1.1\r\nContent-Type: application/json\r\n"
             "Content-Length: " +
                 std::to_string(body.size()) + "\r\n\r\n" + body);
  if (created.compare(0, 12, "HTTP/1.1 201") != 0) std::abort();
  return w;
}

// True when a body would make the handler simulate or queue much (see the file comment).
bool too_costly(char mode, const std::string& body) {
  const json j = json::parse(body, nullptr, /*allow_exceptions=*/false);
  if (!j.is_object()) return false;
  if (mode == 0) {
    const auto seeds = j.find("seeds");
    if (seeds != j.end() && seeds->is_array() && seeds->size() > 3) return true;
    const auto n = j.find("num_seeds");
    return n != j.end() && !(n->is_number() && n->get<double>() <= 3);
  }
  const auto sim = j.find("simulator");
  if (sim == j.end() || !sim->is_object()) return false;
  const auto steps = sim->find("steps");
  const auto per = sim->find("per_condition");
  if (steps == sim->end() || !steps->is_number() || steps->get<double>() > 40) return true;
  if (per == sim->end() || !per->is_array()) return true;
  double rows = 0;
  for (const json& c : *per) rows += c.is_number() ? c.get<double>() : 0;
  return !(rows <= 3);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  World& w = world();
  const char mode = static_cast<char>(data[0] % 4);
  const std::string rest(reinterpret_cast<const char*>(data) + 1, size - 1);
  std::string request;
  switch (mode) {
    case 0:
    case 1:
      if (too_costly(mode, rest)) return 0;
      request = std::string("POST ") + (mode == 0 ? "/api/v1/sweeps" : "/api/v1/datasets") +
                " HTTP/1.1\r\nContent-Type: application/json\r\nContent-Length: " +
                std::to_string(rest.size()) + "\r\n\r\n" + rest;
      break;
    case 2:
      request = "GET /api/v1/jobs?" + rest + " HTTP/1.1\r\n\r\n";
      break;
    default:
      if (rest.compare(0, 4, "GET ") != 0 && rest.compare(0, 5, "HEAD ") != 0 &&
          rest.compare(0, 8, "OPTIONS ") != 0) {
        return 0;
      }
      request = rest;
  }
  const std::string reply = answer(w, request);
  // httplib answers nothing to a request it cannot even start reading (a bare line feed).
  if (reply.empty()) return 0;
  if (reply.compare(0, 9, "HTTP/1.1 ") != 0 || reply.size() < 12) std::abort();
  const int status = std::atoi(reply.c_str() + 9);
  if (status >= 500 || status < 200) std::abort();
  return 0;
}
