// phri train: trains one job (dataset folder, flags, seed, config) and writes metrics.json,
// latent.csv and checkpoint.safetensors into --out, with the resume state beside them.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "cli/exit_code.h"
#include "cli/stop_signals.h"
#include "phri/checkpoint.h"
#include "phri/file_io.h"
#include "phri/job_data.h"
#include "phri/resume_state.h"
#include "phri/train_config.h"
#include "phri/trainer.h"

namespace phri::cli {
namespace {

struct TrainArgs {
  std::string data;
  std::string flags = "+D+A+C";
  uint64_t seed = 0;
  std::string preset = "paper";
  std::vector<std::string> sets;
  std::string out;
  bool resume = false;
  int threads = 1;
  bool quiet = false;
};

Status check_output_dir(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec)) {
    return Status::InvalidArgument(dir + ": exists and is not a folder");
  }
  fs::create_directories(dir, ec);
  if (ec) return Status::IoError(dir + ": cannot create folder: " + ec.message());
  return Status::Ok();
}

// Progress on stderr: a live step counter on a terminal (at most 4 updates a second), one
// line per epoch always.
class Progress {
 public:
  Progress(bool quiet, int epochs)
      : quiet_(quiet), tty_(::isatty(STDERR_FILENO) == 1), epochs_(epochs) {}

  void step(int epoch, long step, long per_epoch, double loss) {
    if (quiet_ || !tty_) return;
    const auto now = Clock::now();
    if (step != per_epoch && now - last_ < std::chrono::milliseconds(250)) return;
    last_ = now;
    std::fprintf(stderr, "\repoch %d/%d  step %ld/%ld  loss %.4f   ", epoch, epochs_, step,
                 per_epoch, loss);
  }

  void epoch(const EpochRecord& r) {
    if (quiet_) return;
    std::fprintf(stderr,
                 "%sepoch %d/%d  loss %.4f  val obs_mse %.5f  action_mse %.5f  policy_mse "
                 "%.5f  (%.1f s)\n",
                 tty_ ? "\r" : "", r.epoch, epochs_, r.loss, r.val.obs_mse, r.val.action_mse,
                 r.val.policy_mse, r.seconds);
  }

 private:
  using Clock = std::chrono::steady_clock;
  bool quiet_, tty_;
  int epochs_;
  Clock::time_point last_{};
};

int run_train(const TrainArgs& a) {
  // SIGINT or SIGTERM stops the job between two steps; it can be resumed.
  std::atomic<bool> interrupted{false};
  StopSignals stop_signals;
  stop_signals.watch([&interrupted] { interrupted.store(true); });
  Result<Flags> flags = parse_flags(a.flags);
  if (!flags.ok()) return exit_code_for(flags.status());
  Result<TrainConfig> preset = preset_config(a.preset);
  if (!preset.ok()) return exit_code_for(preset.status());
  TrainConfig config = *preset;
  for (const std::string& assignment : a.sets) {
    Status s = apply_override(config, assignment);
    if (!s.ok()) return exit_code_for(Status::InvalidArgument("--set " + s.message()));
  }
  if (a.threads < 1 || a.threads > 1024) {
    return exit_code_for(Status::InvalidArgument("--threads must be in [1, 1024]"));
  }
  if (Status s = check_output_dir(a.out); !s.ok()) return exit_code_for(s);
  // Read and staged into the output folder one trajectory at a time: the job's memory does not
  // grow with their length.
  Result<JobData> data = stage_dataset_folder(a.data, a.out);
  if (!data.ok()) return exit_code_for(data.status());

  namespace fs = std::filesystem;
  nlohmann::json job = to_json(config);
  job["flags"] = to_string(*flags);
  job["seed"] = a.seed;
  job["preset"] = a.preset;

  Progress progress(a.quiet, config.epochs);
  TrainOutcome partial;  // the epochs so far, for metrics.json after every epoch
  if (a.resume) {
    Result<ResumeState> state = read_resume_state((fs::path(a.out) / kResumeStateFile).string());
    if (state.ok()) partial.epochs = state->epochs;
  }
  TrainHooks hooks;
  hooks.threads = a.threads;
  hooks.cancel = &interrupted;
  hooks.state_dir = a.out;
  hooks.resume = a.resume;
  hooks.checkpoint_path = (fs::path(a.out) / "checkpoint.safetensors").string();
  hooks.best_checkpoint_path = (fs::path(a.out) / "checkpoint-best.safetensors").string();
  hooks.on_progress = [&](int epoch, long step, long per_epoch, double loss) {
    progress.step(epoch, step, per_epoch, loss);
  };
  const std::string metrics_path = (fs::path(a.out) / "metrics.json").string();
  Status write_status;
  hooks.on_epoch = [&](const EpochRecord& r) {
    progress.epoch(r);
    // metrics.json so far (test is null until the last epoch).
    nlohmann::json m = {{"config", job}, {"epochs", nlohmann::json::array()}, {"test", nullptr}};
    partial.epochs.push_back(r);
    for (const EpochRecord& e : partial.epochs) m["epochs"].push_back(to_json(e));
    if (Status s = write_file_atomic(metrics_path, m.dump(2) + "\n"); !s.ok()) write_status = s;
  };

  Result<TrainOutcome> outcome = train(*data, config, *flags, a.seed, hooks);
  if (!outcome.ok()) {
    if (outcome.status().code() == Status::Code::kCancelled) {
      std::fprintf(stderr, "\nphri: %s; continue with --resume\n",
                   outcome.status().message().c_str());
      return 1;
    }
    return exit_code_for(outcome.status());
  }
  if (!write_status.ok()) return exit_code_for(write_status);
  if (Status s = write_file_atomic(metrics_path, metrics_json(job, *outcome).dump(2) + "\n");
      !s.ok()) {
    return exit_code_for(s);
  }
  if (Status s = write_file_atomic((fs::path(a.out) / "latent.csv").string(), latent_csv(*outcome));
      !s.ok()) {
    return exit_code_for(s);
  }
  if (!a.quiet) {
    std::fprintf(stderr, "test obs_mse %.5f  action_mse %.5f  policy_mse %.5f\nwrote %s\n",
                 outcome->test.obs_mse, outcome->test.action_mse, outcome->test.policy_mse,
                 a.out.c_str());
  }
  return 0;
}

}  // namespace

void register_train(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<TrainArgs>();
  CLI::App* cmd = app.add_subcommand("train",
                                     "Train one job (docs/model.md#training) and write "
                                     "metrics.json, latent.csv and checkpoint.safetensors");
  cmd->add_option("--data", args->data,
                  "Dataset folder (manifest.json + CSVs, docs/formats.md#dataset-folder)")
      ->required();
  cmd->add_option("--flags", args->flags, "Ablation condition, e.g. +D+A+C or -D-A-C")
      ->capture_default_str();
  cmd->add_option("--seed", args->seed, "Job seed: every number follows from it")
      ->capture_default_str();
  cmd->add_option("--preset", args->preset, "paper | quick | smoke")->capture_default_str();
  cmd->add_option("--set", args->sets, "Config override key=value (" + config_key_names() + ")");
  cmd->add_option("--out", args->out, "Output folder (created)")->required();
  cmd->add_flag("--resume", args->resume, "Continue from the resume state in --out");
  cmd->add_option("--threads", args->threads, "Worker threads (results do not depend on it)")
      ->capture_default_str();
  cmd->add_flag("--quiet", args->quiet, "No progress on stderr");
  cmd->callback([args, exit_code] { *exit_code = run_train(*args); });
}

}  // namespace phri::cli
