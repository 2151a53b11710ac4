// One phri server process (docs/api.md): the store in <data>/phri.db, the dataset library,
// the executor and the HTTP API, put together, started and stopped in the right order. Listening
// beyond loopback needs a token. Thread-safe: stop() may be called from any thread (e.g. a
// signal watcher) while run() serves.
#pragma once

#include <atomic>
#include <memory>
#include <string>

#include "api/api.h"
#include "data/dataset_library.h"
#include "http/guarded_server.h"
#include "jobs/executor.h"
#include "jobs/slurm_executor.h"
#include "store/migrations.h"
#include "store/store.h"
#include "telemetry/telemetry.h"

namespace phri::server {

struct ServiceOptions {
  std::string data_dir = "data";
  std::string host = "127.0.0.1";
  int port = 8080;  // 0: any free port
  int slots = 1;    // jobs trained at once
  std::string token;
  std::string read_token;      // with token: GET and HEAD only
  bool public_read = false;    // with token: reads need none
  bool metrics_open = false;   // with token: GET /metrics needs none
  std::string web_dir;         // the dashboard's static files
  std::string migrations_dir;  // NNNN_*.sql
  bool demo = false;           // on an empty data folder: the default dataset and the quick sweep
  int http_threads = 16;
  size_t max_upload_bytes = size_t{1} << 30;
  int read_timeout_s = 30;            // a client silent this long mid-request is cut off
  double request_timeout_s = 10;      // a request's line and headers must arrive within this
  int64_t max_queued_jobs = 1000000;  // POST /sweeps beyond: 429
  std::string executor = "local";     // "local" or "slurm"
  // For the Slurm executor; data_dir comes from above, an empty server_url becomes this
  // server's address and an empty worker_binary this very binary.
  SlurmOptions slurm;
};

// True for 127.0.0.0/8, ::1 and "localhost".
bool is_loopback(const std::string& host);

class Service {
 public:
  // Checks the options (InvalidArgument for a non-loopback host without a token, a read token
  // without a token, equal to it, or with public_read), prepares the
  // data folder and takes its lock (FailedPrecondition while another phri serves it), opens the
  // store (applying migrations) and binds the port (IoError when busy).
  static Result<std::unique_ptr<Service>> open(const ServiceOptions& options);
  ~Service();

  // The bound port (useful with port 0).
  int port() const { return port_; }
  // Requeues interrupted jobs, seeds the demo when asked, prints "listening on http://…" to
  // stderr and serves until stop(). Then running jobs go back to the queue and the store is
  // flushed. Returns the first failure, if any.
  Status run();
  // Stops accepting requests; run() then winds down and returns.
  void stop();

 private:
  explicit Service(const ServiceOptions& options);
  Status seed_demo();

  const ServiceOptions options_;
  std::unique_ptr<Store> store_;
  Telemetry telemetry_;
  std::unique_ptr<DatasetLibrary> datasets_;
  std::unique_ptr<JobExecutor> executor_;
  std::unique_ptr<Api> api_;
  GuardedServer http_;
  int port_ = 0;
  int lock_fd_ = -1;  // flock on <data>/phri.lock, released when the process ends
  std::atomic<bool> stop_requested_{false};
  std::atomic<bool> serving_done_{false};
};

}  // namespace phri::server
