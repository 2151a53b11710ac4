#include "jobs/slurm_executor.h"

#include <pwd.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>

#include "jobs/job_files.h"
#include "jobs/job_outcome.h"
#include "jobs/subprocess.h"
#include "phri/file_io.h"
#include "store/clock.h"

namespace phri::server {
namespace {

namespace fs = std::filesystem;

// sbatch, squeue and scancel answer within seconds unless the controller is unreachable.
constexpr int kCommandTimeout = 60;

void log_job(int64_t id, const std::string& what) {
  std::cerr << "phri: job " << id << " " << what << "\n";
}

// 32 hex digits from the kernel's random source.
Result<std::string> random_token() {
  std::ifstream in("/dev/urandom", std::ios::binary);
  unsigned char bytes[16];
  if (!in.read(reinterpret_cast<char*>(bytes), sizeof bytes)) {
    return Status::IoError("cannot read /dev/urandom");
  }
  static const char* hex = "0123456789abcdef";
  std::string token;
  for (unsigned char b : bytes) {
    token += hex[b >> 4];
    token += hex[b & 15];
  }
  return token;
}

// A word the shell takes literally.
std::string shell_word(const std::string& word) {
  std::string out = "'";
  for (char c : word) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string user_name() {
  const struct passwd* pw = ::getpwuid(::getuid());
  return pw ? pw->pw_name : std::to_string(::getuid());
}

std::string trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t\r\n");
  if (a == std::string::npos) return "";
  return s.substr(a, s.find_last_not_of(" \t\r\n") - a + 1);
}

// The last non-empty line of a file, or "".
std::string last_line(const std::string& path) {
  std::ifstream in(path);
  std::string line, last;
  while (std::getline(in, line)) {
    if (!trim(line).empty()) last = trim(line);
  }
  return last;
}

}  // namespace

SlurmExecutor::SlurmExecutor(Store& store, SlurmOptions options)
    : store_(store), options_(std::move(options)) {}

SlurmExecutor::~SlurmExecutor() {
  shutdown();
}

std::string SlurmExecutor::tool(const std::string& name) const {
  return options_.bin_dir.empty() ? name : (fs::path(options_.bin_dir) / name).string();
}

void SlurmExecutor::complain(const std::string& message) {
  std::lock_guard<std::mutex> lock(log_mu_);
  if (message == last_complaint_) return;
  last_complaint_ = message;
  std::cerr << "phri: slurm: " << message << "\n";
}

Status SlurmExecutor::start() {
  Result<int64_t> requeued = store_.requeue_unleased_running();
  if (!requeued.ok()) return requeued.status();
  if (*requeued > 0) {
    std::cerr << "phri: " << *requeued << " job(s) interrupted earlier go back to the queue\n";
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    started_ = true;
  }
  std::cerr << "phri: slurm executor: up to " << options_.max_submitted
            << " jobs at once, workers reach this server at " << options_.server_url << "\n";
  thread_ = std::thread([this] { loop(); });
  return Status::Ok();
}

void SlurmExecutor::notify() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    wake_ = true;
  }
  cv_.notify_all();
}

void SlurmExecutor::loop() {
  std::unique_lock<std::mutex> lock(mu_);
  while (!stopping_) {
    // The scheduler's commands run unlocked: a cancel never waits for a slow controller.
    lock.unlock();
    reconcile();
    submit();
    lock.lock();
    if (stopping_) break;
    cv_.wait_for(lock, std::chrono::seconds(options_.poll_seconds),
                 [this] { return stopping_ || wake_; });
    wake_ = false;
  }
}

int SlurmExecutor::busy_slots() const {
  Result<JobCounts> counts = store_.job_counts();
  return counts.ok() ? static_cast<int>(counts->running) : 0;
}

void SlurmExecutor::submit() {
  Result<std::vector<WorkerLease>> out = store_.active_leases();
  if (!out.ok()) return complain("cannot read the leases: " + out.status().message());
  const int64_t room = options_.max_submitted - static_cast<int64_t>(out->size());
  if (room <= 0) return;
  Result<std::vector<JobRecord>> queued = store_.unleased_queued_jobs(room);
  if (!queued.ok()) return complain("cannot read the queue: " + queued.status().message());
  for (const JobRecord& job : *queued) {
    Status s = submit_one(job);
    if (!s.ok()) {
      // The controller is likely down or refusing: the job stays queued for the next poll.
      return complain("cannot submit job " + std::to_string(job.id) + ": " + s.message());
    }
  }
}

Status SlurmExecutor::submit_one(const JobRecord& job) {
  Result<std::string> token = random_token();
  if (!token.ok()) return token.status();
  WorkerLease lease{job.id, *token, "", unix_now()};
  // The lease exists before the worker can ask for it.
  Status s = store_.put_lease(lease);
  if (!s.ok()) return s;
  const std::string folder = job_folder(options_.data_dir, job.id);
  const std::string script = (fs::path(folder) / "worker.sbatch").string();
  std::ostringstream text;
  text << "#!/bin/sh\n"
       << "# phri job " << job.id << " (" << job.condition << ", seed " << job.seed << ")\n"
       << "export PHRI_WORKER_TOKEN=" << shell_word(*token) << "\n"
       << "exec " << shell_word(options_.worker_binary) << " worker --server "
       << shell_word(options_.server_url) << " --job " << job.id << " --threads "
       << options_.worker_threads << "\n";
  s = make_dirs(folder);
  if (s.ok()) s = write_file_atomic(script, text.str());
  if (s.ok()) {
    std::error_code ec;
    fs::permissions(script, fs::perms::owner_read | fs::perms::owner_write, ec);
  }
  std::vector<std::string> argv = {tool("sbatch"), "--parsable",
                                   "--job-name=phri-job-" + std::to_string(job.id),
                                   "--output=" + (fs::path(folder) / "slurm-%j.out").string(),
                                   "--cpus-per-task=" + std::to_string(options_.worker_threads)};
  if (!options_.partition.empty()) argv.push_back("--partition=" + options_.partition);
  argv.insert(argv.end(), options_.args.begin(), options_.args.end());
  argv.push_back(script);
  Result<CommandResult> run =
      s.ok() ? run_command(argv, kCommandTimeout) : Result<CommandResult>(s);
  if (run.ok() && run->exit_code != 0) {
    run = Status::IoError(describe_command(argv) + " exited with " +
                          std::to_string(run->exit_code) + ": " + trim(run->err));
  }
  if (!run.ok()) {
    store_.drop_lease(job.id, /*requeue=*/false);
    return run.status();
  }
  // "12345" or "12345;cluster".
  lease.scheduler_id = trim(run->out.substr(0, run->out.find(';')));
  s = store_.put_lease(lease);
  if (!s.ok()) return s;
  // Cancelled while sbatch ran: the new Slurm job goes too.
  Result<JobRecord> now = store_.job(job.id);
  if (now.ok() && is_final(now->state)) {
    run_command({tool("scancel"), lease.scheduler_id}, kCommandTimeout);
    store_.drop_lease(job.id, /*requeue=*/false);
    return Status::Ok();
  }
  {
    std::lock_guard<std::mutex> lock(log_mu_);
    last_complaint_.clear();
  }
  log_job(job.id, "submitted to Slurm as job " + lease.scheduler_id);
  return Status::Ok();
}

void SlurmExecutor::reconcile() {
  Result<std::vector<WorkerLease>> leases = store_.active_leases();
  if (!leases.ok()) return complain("cannot read the leases: " + leases.status().message());
  if (leases->empty()) return;
  // Listed before the jobs are read back: a worker reports its result before its Slurm job
  // ends, so a job missing from the list whose phri job is still unfinished has been lost.
  const std::vector<std::string> argv = {tool("squeue"), "--noheader", "--format=%i",
                                         "--user=" + user_name()};
  Result<CommandResult> run = run_command(argv, kCommandTimeout);
  if (!run.ok() || run->exit_code != 0) {
    return complain("cannot list jobs (" + describe_command(argv) +
                    "): " + (run.ok() ? trim(run->err) : run.status().message()));
  }
  std::set<std::string> present;
  std::istringstream lines(run->out);
  for (std::string line; std::getline(lines, line);) {
    line = trim(line);
    // An array task "123_4" belongs to job 123.
    if (!line.empty()) present.insert(line.substr(0, line.find('_')));
  }
  for (const WorkerLease& lease : *leases) {
    if (lease.scheduler_id.empty() || present.count(lease.scheduler_id)) continue;
    Result<JobRecord> job = store_.job(lease.job_id);
    if (!job.ok() || is_final(job->state)) continue;
    lost(lease);
  }
}

void SlurmExecutor::lost(const WorkerLease& lease) {
  std::string state = "state unknown";
  Result<CommandResult> acct =
      run_command({tool("sacct"), "--noheader", "--allocations", "--parsable2", "--format=State",
                   "--jobs", lease.scheduler_id},
                  kCommandTimeout);
  if (acct.ok() && acct->exit_code == 0 && !trim(acct->out).empty()) state = trim(acct->out);
  const std::string log = (fs::path(job_folder(options_.data_dir, lease.job_id)) /
                           ("slurm-" + lease.scheduler_id + ".out"))
                              .string();
  int losses = 0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    losses = ++losses_[lease.job_id];
  }
  std::string why = "Slurm job " + lease.scheduler_id + " ended (" + state + ") without a result";
  const std::string tail = last_line(log);
  if (!tail.empty()) why += "; its log " + log + " ends: " + tail;
  if (losses < options_.max_losses) {
    store_.drop_lease(lease.job_id, /*requeue=*/true);
    log_job(lease.job_id, why + "; back to the queue (" + std::to_string(losses) + " of " +
                              std::to_string(options_.max_losses) + " losses)");
    return;
  }
  store_.drop_lease(lease.job_id, /*requeue=*/false);
  store_.finish_failed(lease.job_id, why + " (" + std::to_string(losses) + " times)", unix_now());
  log_job(lease.job_id, "failed: " + why);
}

Result<JobState> SlurmExecutor::cancel(int64_t job_id) {
  std::lock_guard<std::mutex> lock(mu_);
  Result<JobRecord> job = store_.job(job_id);
  if (!job.ok()) return job.status();
  if (is_final(job->state)) return already_ended(*job);
  Result<std::optional<WorkerLease>> lease = store_.lease(job_id);
  if (!lease.ok()) return lease.status();
  Result<bool> cancelled = store_.cancel_leased(job_id, unix_now());
  if (!cancelled.ok()) return cancelled.status();
  if (!*cancelled) {  // it ended meanwhile: say how
    job = store_.job(job_id);
    return job.ok() ? already_ended(*job) : job.status();
  }
  if (lease->has_value() && !(*lease)->scheduler_id.empty()) {
    Result<CommandResult> run =
        run_command({tool("scancel"), (*lease)->scheduler_id}, kCommandTimeout);
    if (!run.ok() || run->exit_code != 0) {
      complain("scancel " + (*lease)->scheduler_id +
               " failed: " + (run.ok() ? trim(run->err) : run.status().message()) +
               " (its worker stops at its next report)");
    }
  }
  log_job(job_id, "cancelled");
  return JobState::kCancelled;
}

Status SlurmExecutor::retry(int64_t job_id) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    Status s = reset_for_retry(store_, options_.data_dir, job_id);
    if (!s.ok()) return s;
    losses_.erase(job_id);
    wake_ = true;
  }
  cv_.notify_all();
  return Status::Ok();
}

void SlurmExecutor::shutdown() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!started_) return;
    started_ = false;
    stopping_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

}  // namespace phri::server
