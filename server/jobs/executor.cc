#include "jobs/executor.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <iostream>
#include <optional>

#include "analysis/latent_separability.h"
#include "jobs/job_files.h"
#include "jobs/job_outcome.h"
#include "jobs/provenance.h"
#include "phri/file_io.h"
#include "phri/resume_state.h"
#include "phri/train_config.h"
#include "phri/trainer.h"
#include "store/clock.h"

namespace phri::server {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// Training yields the CPU to the HTTP threads (nice 10 weighs about a tenth of nice 0).
constexpr int kTrainingNice = 10;
// A job trains on its slot's thread alone, so that thread's CPU time is all the job's.
constexpr int kTrainingThreads = 1;
// How often a running job writes its progress and throughput.
constexpr auto kProgressPeriod = std::chrono::milliseconds(500);

void lower_thread_priority() {
  const pid_t tid = static_cast<pid_t>(::syscall(SYS_gettid));
  if (::getpriority(PRIO_PROCESS, static_cast<id_t>(tid)) < kTrainingNice) {
    ::setpriority(PRIO_PROCESS, static_cast<id_t>(tid), kTrainingNice);
  }
}

void log_job(int64_t id, const std::string& what) {
  std::cerr << "phri: job " << id << " " << what << "\n";
}

// A job that succeeded or failed keeps what trained it; one stopped (cancelled, or to resume at
// the next start) does not.
void keep_provenance(Store& store, int64_t job_id, const Result<TrainOutcome>& outcome,
                     const JobProvenance& provenance) {
  if (!outcome.ok() && outcome.status().code() == Status::Code::kCancelled) return;
  Status s = store.record_provenance(job_id, provenance);
  if (!s.ok()) log_job(job_id, "cannot record its provenance: " + s.message());
}

// How often the end of a job is tried again when the store cannot record it (a full disk),
// one second apart, before the job is left running in the store for the next start to requeue.
constexpr int kRecordAttempts = 60;

// A resume state that cannot be read (truncated, overwritten) is set aside and the job starts
// over from epoch 0, ending with the numbers of a fresh run, rather than failing at every start.
void discard_unusable_resume_state(Store& store, int64_t job_id, const std::string& state_dir) {
  const std::string path = (fs::path(state_dir) / kResumeStateFile).string();
  std::error_code ec;
  if (!fs::exists(path, ec)) return;
  Result<ResumeState> state = read_resume_state(path);
  if (state.ok() || state.status().code() == Status::Code::kNotFound) return;
  const std::string aside = path + ".unusable";
  fs::rename(path, aside, ec);
  if (ec) fs::remove(path, ec);
  Status s = store.restart_job(job_id);
  log_job(job_id, "cannot resume: " + state.status().message() +
                      "; it starts over from epoch 0 (the file is kept as " + aside + ")" +
                      (s.ok() ? "" : " (its old epochs not dropped: " + s.message() + ")"));
}

}  // namespace

Executor::Executor(Store& store, DatasetLibrary& datasets, Telemetry& telemetry, Options options)
    : store_(store), datasets_(datasets), telemetry_(telemetry), options_(std::move(options)) {}

Executor::~Executor() {
  shutdown();
}

int Executor::busy_slots() const {
  std::lock_guard<std::mutex> lock(mu_);
  return busy_;
}

Status Executor::start() {
  Result<int64_t> taken_back = store_.drop_active_leases();
  if (!taken_back.ok()) return taken_back.status();
  if (*taken_back > 0) {
    std::cerr << "phri: " << *taken_back
              << " job(s) handed to Slurm earlier are taken back by this local executor\n";
  }
  Result<int64_t> requeued = store_.requeue_running();
  if (!requeued.ok()) return requeued.status();
  if (*requeued > 0) {
    std::cerr << "phri: " << *requeued << " job(s) interrupted earlier go back to the queue\n";
  }
  // TBB's worker pool must hold a thread per slot beside the threads that only wait.
  parallelism_ = std::make_unique<tbb::global_control>(
      tbb::global_control::max_allowed_parallelism,
      std::max<size_t>(
          static_cast<size_t>(options_.slots) + 1,
          tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism)));
  arena_ = std::make_unique<tbb::task_arena>(options_.slots, /*reserved_for_masters=*/0);
  {
    std::lock_guard<std::mutex> lock(mu_);
    started_ = true;
  }
  dispatcher_ = std::thread([this] { dispatch_loop(); });
  return Status::Ok();
}

void Executor::notify() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    wake_ = true;
  }
  cv_.notify_all();
}

void Executor::dispatch_loop() {
  std::unique_lock<std::mutex> lock(mu_);
  while (!stopping_) {
    if (busy_ >= options_.slots) {
      cv_.wait(lock, [this] { return stopping_ || busy_ < options_.slots; });
      continue;
    }
    // Claimed under mu_, so that a cancel sees the job either queued or running.
    Result<std::optional<JobRecord>> next = store_.claim_next_job(unix_now());
    if (!next.ok()) {
      std::cerr << "phri: cannot read the queue: " << next.status().message() << "\n";
      cv_.wait_for(lock, std::chrono::seconds(1), [this] { return stopping_; });
      continue;
    }
    if (!next->has_value()) {
      // Polling as well as waiting: a job queued by another path is never left behind.
      cv_.wait_for(lock, std::chrono::seconds(1), [this] { return stopping_ || wake_; });
      wake_ = false;
      continue;
    }
    JobRecord job = std::move(**next);
    auto running = std::make_shared<Running>();
    running_[job.id] = running;
    ++busy_;
    arena_->enqueue([this, job, running] { run(job, running); });
  }
}

void Executor::run(const JobRecord& job, const std::shared_ptr<Running>& running) {
  lower_thread_priority();
  log_job(job.id, "started (" + job.condition + ", seed " + std::to_string(job.seed) +
                      (job.attempts > 1 ? ", resuming" : "") + ")");
  Result<TrainOutcome> outcome = Status::Internal("not run");
  std::optional<TrainingMeter> meter;  // from the start of train()
  try {
    Result<std::shared_ptr<const JobData>> dataset = datasets_.load_job_data(job.dataset_id);
    Result<TrainConfig> config = job_config(job.config);
    Result<Flags> flags = parse_flags(job.condition);
    if (!dataset.ok()) {
      outcome = dataset.status();
    } else if (!config.ok()) {
      outcome = config.status();
    } else if (!flags.ok()) {
      outcome = flags.status();
    } else {
      const std::string folder = job_folder(options_.data_dir, job.id);
      Status s = make_dirs(folder);
      if (!s.ok()) {
        outcome = s;
      } else {
        const double per_epoch = epoch_sample_steps(**dataset);
        const int epochs = config->epochs;
        Clock::time_point last_write = Clock::now();
        double unreported = 0;
        TrainHooks hooks;
        hooks.cancel = &running->cancel;
        hooks.state_dir = resume_state_dir(options_.data_dir, job.id);
        discard_unusable_resume_state(store_, job.id, hooks.state_dir);
        hooks.resume = true;
        hooks.checkpoint_path = checkpoint_path(options_.data_dir, job.id) + ".partial";
        hooks.best_checkpoint_path = best_checkpoint_path(options_.data_dir, job.id) + ".partial";
        hooks.threads = kTrainingThreads;
        hooks.on_progress = [&](int epoch, long step, long steps_per_epoch, double) {
          if (steps_per_epoch > 0) unreported += per_epoch / static_cast<double>(steps_per_epoch);
          const Clock::time_point now = Clock::now();
          if (now - last_write < kProgressPeriod) return;
          last_write = now;
          telemetry_.add_sample_steps(unreported);
          unreported = 0;
          store_.update_progress(
              job.id, job_progress(epochs_trained(epoch, step, steps_per_epoch), epochs));
        };
        hooks.on_epoch = [&](const EpochRecord& record) {
          telemetry_.add_sample_steps(unreported);
          unreported = 0;
          Status r = store_.record_epoch(job.id, record, job_progress(record.epoch, epochs));
          if (!r.ok()) log_job(job.id, "cannot record epoch: " + r.message());
        };
        meter.emplace(CpuClock::kThread);
        outcome = train(**dataset, *config, *flags, job.seed, hooks);
      }
    }
  } catch (const std::exception& e) {
    outcome = Status::Internal(std::string("training stopped: ") + e.what());
  }
  // A job that failed before its training began has the binary and host, and zero cost.
  keep_provenance(store_, job.id, outcome,
                  meter ? meter->stop("local", kTrainingThreads) : this_binary("local"));
  settle(job.id, outcome, *running);
}

void Executor::settle(int64_t job_id, const Result<TrainOutcome>& outcome, const Running& running) {
  Status kept;
  std::string etag;
  LatentSeparability separability;
  if (outcome.ok()) {
    separability = score_latents(outcome->latents);
    Result<std::string> digest = keep_checkpoint(options_.data_dir, job_id);
    if (digest.ok())
      etag = *digest;
    else
      kept = digest.status();
  }
  std::unique_lock<std::mutex> lock(mu_);
  for (int attempt = 1;; ++attempt) {
    Status s;
    const double now = unix_now();
    std::string what;
    if (outcome.ok() && kept.ok()) {
      s = store_.finish_succeeded(job_id, *outcome, separability, etag, now);
      what = "succeeded";
    } else if (outcome.ok()) {
      s = store_.finish_failed(job_id, "cannot keep the checkpoint: " + kept.message(), now);
      what = "failed: cannot keep the checkpoint: " + kept.message();
    } else if (outcome.status().code() == Status::Code::kCancelled && running.requeue) {
      s = store_.requeue(job_id);
      what = "stopped; it resumes at the next start";
    } else if (outcome.status().code() == Status::Code::kCancelled) {
      s = store_.finish_cancelled(job_id, now);
      what = "cancelled";
    } else {
      s = store_.finish_failed(job_id, outcome.status().message(), now);
      what = "failed: " + outcome.status().message();
    }
    // A store that cannot write (a full disk) is tried again: the job's end is not lost, and
    // its slot stays taken, since no other job could record anything either.
    if (!s.ok() && !stopping_ && attempt < kRecordAttempts) {
      if (attempt == 1) {
        log_job(job_id,
                what + " (cannot record it yet: " + s.message() + "; trying again every second)");
      }
      cv_.wait_for(lock, std::chrono::seconds(1), [this] { return stopping_; });
      continue;
    }
    if (!s.ok()) {
      what += " (not recorded: " + s.message() +
              "; it stays running in the store and goes back to the queue at the next start)";
    } else if (attempt > 1) {
      what += " (recorded after " + std::to_string(attempt) + " tries)";
    }
    log_job(job_id, what);
    break;
  }
  running_.erase(job_id);
  --busy_;
  // Under the lock: once busy_ is 0 a shutdown may return and the executor go away.
  cv_.notify_all();
}

Result<JobState> Executor::cancel(int64_t job_id) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = running_.find(job_id);
  if (it != running_.end()) {
    it->second->cancel = true;
    return JobState::kRunning;
  }
  Result<bool> cancelled = store_.cancel_if_queued(job_id, unix_now());
  if (!cancelled.ok()) return cancelled.status();
  if (*cancelled) return JobState::kCancelled;
  Result<JobRecord> job = store_.job(job_id);
  if (!job.ok()) return job.status();
  return already_ended(*job);
}

Status Executor::retry(int64_t job_id) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (running_.count(job_id)) {
      return Status::FailedPrecondition("job " + std::to_string(job_id) + " is running")
          .with_field("id");
    }
    Status s = reset_for_retry(store_, options_.data_dir, job_id);
    if (!s.ok()) return s;
    wake_ = true;
  }
  cv_.notify_all();
  return Status::Ok();
}

void Executor::shutdown() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!started_) return;
    started_ = false;
    stopping_ = true;
    for (auto& [id, running] : running_) {
      running->requeue = true;
      running->cancel = true;
    }
  }
  cv_.notify_all();
  if (dispatcher_.joinable()) dispatcher_.join();
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait(lock, [this] { return busy_ == 0; });
}

}  // namespace phri::server
