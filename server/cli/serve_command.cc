// phri serve: the experiment server (docs/api.md) in the foreground. SIGINT or SIGTERM
// stops it cleanly: no new requests, running jobs back to the queue (they resume at the next
// start), the database flushed.
#include <signal.h>

#include <cstdlib>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cli/commands.h"
#include "cli/exit_code.h"
#include "cli/stop_signals.h"
#include "service.h"

namespace phri::cli {
namespace {

using server::SlurmOptions;

struct ServeArgs {
  server::ServiceOptions options;
  std::string token;
  int jobs = 0;
  int64_t max_upload_mb = 1024;
  int read_timeout_s = 30;
  double request_timeout_s = 10;
  std::string slurm_args;  // one string, split on blanks
};

std::vector<std::string> split_words(const std::string& text) {
  std::vector<std::string> words;
  std::istringstream in(text);
  for (std::string w; in >> w;) words.push_back(w);
  return words;
}

int serve(const ServeArgs& args) {
  server::ServiceOptions options = args.options;
  options.token = args.token;
  if (options.token.empty()) {
    if (const char* env = std::getenv("PHRI_TOKEN")) options.token = env;
  }
  options.slots = args.jobs > 0
                      ? args.jobs
                      : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  if (args.jobs > 0) options.slurm.max_submitted = args.jobs;
  options.slurm.args = split_words(args.slurm_args);
  options.max_upload_bytes = static_cast<size_t>(args.max_upload_mb) << 20;
  options.read_timeout_s = args.read_timeout_s;
  options.request_timeout_s = args.request_timeout_s;

  // A client that hangs up mid-answer must not end the server.
  signal(SIGPIPE, SIG_IGN);
  // Beyond a file size limit (ulimit -f) a write fails with EFBIG, an error like a full disk,
  // instead of the signal ending the process.
  signal(SIGXFSZ, SIG_IGN);
  // Signals go to one watcher thread: blocked before any other thread exists.
  StopSignals stop_signals;

  Result<std::unique_ptr<server::Service>> service = server::Service::open(options);
  if (!service.ok()) return exit_code_for(service.status());
  server::Service* svc = service->get();
  stop_signals.watch([svc] { svc->stop(); });
  Status s = svc->run();
  stop_signals.unwatch();
  service->reset();
  return exit_code_for(s);
}

}  // namespace

void register_serve(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<ServeArgs>();
  args->options.web_dir = PHRI_SOURCE_DIR "/web";
  args->options.migrations_dir = PHRI_SOURCE_DIR "/migrations";
  CLI::App* cmd =
      app.add_subcommand("serve", "Run the experiment server: REST API, dashboard, jobs");
  cmd->add_option("--data", args->options.data_dir, "data folder (database, datasets, jobs)")
      ->capture_default_str();
  cmd->add_option("--host", args->options.host,
                  "address to listen on; beyond loopback a token is required")
      ->capture_default_str();
  cmd->add_option("--port", args->options.port, "port (0: any free port)")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  cmd->add_option("--jobs", args->jobs,
                  "jobs trained at once (default: hardware threads; with --executor slurm: jobs "
                  "handed to Slurm at once, default 100)")
      ->check(CLI::Range(1, 1024));
  cmd->add_option("--token", args->token,
                  "bearer token required by every API request, reads included (default: "
                  "$PHRI_TOKEN); /api/v1/health stays open but says only ok without it, the "
                  "dashboard's files stay open");
  cmd->add_option("--read-token", args->options.read_token,
                  "a second bearer token, for GET and HEAD only (sharing a dashboard); changes "
                  "with it get 403. Needs --token");
  cmd->add_flag("--public-read", args->options.public_read,
                "with --token: reads need no token (only changes do), as before the token "
                "covered reads");
  cmd->add_flag("--metrics-open", args->options.metrics_open,
                "with --token: GET /metrics (Prometheus) needs no token");
  cmd->add_option("--web", args->options.web_dir, "the dashboard's folder")->capture_default_str();
  cmd->add_option("--migrations", args->options.migrations_dir, "schema migrations folder")
      ->capture_default_str();
  cmd->add_option("--max-upload-mb", args->max_upload_mb,
                  "largest upload (a dataset import, a worker's state or checkpoint), in MiB")
      ->check(CLI::Range(1, 65536))
      ->capture_default_str();
  cmd->add_option("--max-queued-jobs", args->options.max_queued_jobs,
                  "POST /sweeps is refused (429) while this many jobs wait")
      ->check(CLI::Range(int64_t{1}, int64_t{1} << 40))
      ->capture_default_str();
  cmd->add_option("--read-timeout", args->read_timeout_s,
                  "seconds a client may stay silent while sending a request")
      ->check(CLI::Range(1, 3600))
      ->capture_default_str();
  cmd->add_option("--request-timeout", args->request_timeout_s,
                  "seconds from a request's first byte to its last header line (a slower "
                  "client is answered 408); its body then has this long plus 1 s per 64 KiB")
      ->check(CLI::Range(0.1, 3600.0))
      ->capture_default_str();
  cmd->add_option("--executor", args->options.executor,
                  "where jobs train: local (threads of this process) or slurm (one sbatch job "
                  "each, running phri worker)")
      ->check(CLI::IsMember({"local", "slurm"}))
      ->capture_default_str();
  SlurmOptions& slurm = args->options.slurm;
  cmd->add_option("--slurm-partition", slurm.partition,
                  "sbatch --partition (default: the "
                  "cluster's default partition)");
  cmd->add_option("--slurm-args", args->slurm_args,
                  "more sbatch arguments, blank-separated (e.g. \"--time=2:00:00 --mem=2G\")");
  cmd->add_option("--slurm-url", slurm.server_url,
                  "the URL workers reach this server at (default: http://<host>:<port>, the "
                  "machine's name when listening on 0.0.0.0)");
  cmd->add_option("--slurm-poll", slurm.poll_seconds, "seconds between squeue reconciliations")
      ->check(CLI::Range(1, 3600))
      ->capture_default_str();
  cmd->add_option("--slurm-max-losses", slurm.max_losses,
                  "Slurm jobs of one phri job that may end without a result before it fails")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  cmd->add_option("--slurm-threads", slurm.worker_threads,
                  "CPUs per Slurm job (--cpus-per-task) and training threads of its worker")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  cmd->add_option("--slurm-bin", slurm.bin_dir,
                  "folder holding sbatch, squeue, scancel and sacct (default: from PATH)");
  cmd->add_option("--slurm-worker", slurm.worker_binary,
                  "the phri binary the workers run (default: this one; it must exist at the "
                  "same path on the compute nodes)");
  cmd->add_flag("--demo", args->options.demo,
                "on an empty data folder, simulate the default dataset and queue the quick sweep");
  cmd->callback([args, exit_code] { *exit_code = serve(*args); });
}

}  // namespace phri::cli
