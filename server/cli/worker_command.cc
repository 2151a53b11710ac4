// phri worker: runs one job for a phri server that handed it to a cluster scheduler (the
// Slurm executor writes this command into each job's batch script).
#include <atomic>
#include <cstdlib>
#include <memory>

#include "cli/commands.h"
#include "cli/exit_code.h"
#include "cli/stop_signals.h"
#include "jobs/worker.h"

namespace phri::cli {

void register_worker(CLI::App& app, int* exit_code) {
  auto options = std::make_shared<server::WorkerOptions>();
  CLI::App* cmd = app.add_subcommand(
      "worker", "Train one job for a phri server (started by the Slurm executor)");
  cmd->add_option("--server", options->server_url, "the server's URL, e.g. http://head:8080")
      ->required();
  cmd->add_option("--token", options->token,
                  "the job's worker token (default: $PHRI_WORKER_TOKEN)");
  cmd->add_option("--job", options->job_id, "the job's id")->required()->check(CLI::PositiveNumber);
  cmd->add_option("--threads", options->threads, "training threads")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  cmd->add_option("--work-dir", options->work_dir,
                  "scratch folder, removed at the end (default: a new one under $TMPDIR)");
  cmd->add_option("--retry-seconds", options->retry_seconds,
                  "how long to retry while the server cannot be reached")
      ->check(CLI::Range(0, 86400))
      ->capture_default_str();
  cmd->callback([options, exit_code] {
    server::WorkerOptions o = *options;
    if (o.token.empty()) {
      if (const char* env = std::getenv("PHRI_WORKER_TOKEN")) o.token = env;
    }
    if (o.token.empty()) {
      *exit_code =
          exit_code_for(Status::InvalidArgument("a worker needs --token or $PHRI_WORKER_TOKEN"));
      return;
    }
    // SIGTERM (scancel, a time limit) or SIGINT: stop at the next step and remove the work
    // folder; the server queues the job again and it resumes from its last epoch.
    std::atomic<bool> interrupted{false};
    StopSignals stop_signals;
    stop_signals.watch([&interrupted] { interrupted.store(true); });
    *exit_code = exit_code_for(server::run_worker(o, &interrupted));
  });
}

}  // namespace phri::cli
