#include "jobs/worker.h"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>

#include "data/archive_import.h"
#include "http/httplib.h"
#include "jobs/job_outcome.h"
#include "jobs/provenance.h"
#include "jobs/worker_protocol.h"
#include "phri/file_io.h"
#include "phri/job_data.h"
#include "phri/trainer.h"

namespace phri::server {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr auto kProgressPeriod = std::chrono::seconds(2);
// A work folder under $TMPDIR: phri-worker-<job id>-<process id>.
constexpr char kWorkFolderPrefix[] = "phri-worker-";

struct Answer {
  int status = 0;
  std::string body;
};

// One server, one job: requests with the lease token, retried while the fault is not ours.
class Session {
 public:
  // interrupted (may be null): when set, a retry's wait ends at once with Cancelled.
  Session(const WorkerOptions& o, const std::atomic<bool>* interrupted)
      : client_(o.server_url),
        options_(o),
        interrupted_(interrupted),
        prefix_("/api/v1/worker/jobs/" + std::to_string(o.job_id)) {
    client_.set_bearer_token_auth(o.token.c_str());
    client_.set_connection_timeout(10, 0);
    client_.set_read_timeout(300, 0);
    client_.set_write_timeout(300, 0);
    client_.set_keep_alive(true);
  }

  // The answer to METHOD prefix+path; IoError once retries are exhausted.
  Result<Answer> call(const std::string& method, const std::string& path,
                      const std::string& body = "", const std::string& type = "application/json") {
    return with_retries([&](Status&) { return send(method, prefix_ + path, body, type); });
  }

  // GET prefix+path with a 200 answer's body written into file as it comes (the Answer's body
  // is then empty; another answer's body is kept in it). IoError when the file cannot be
  // written, or once retries are exhausted.
  Result<Answer> download(const std::string& path, const std::string& file) {
    return with_retries([&](Status& local) {
      std::ofstream out(file, std::ios::binary | std::ios::trunc);
      if (!out) local = Status::IoError(file + ": cannot open for writing");
      int status = 0;
      std::string other;
      httplib::Result r = client_.Get((prefix_ + path).c_str(),
                                      [&](const httplib::Response& res) {
                                        status = res.status;
                                        return local.ok();
                                      },
                                      [&](const char* data, size_t size) {
                                        if (status != 200) {
                                          other.append(data, size);
                                          return true;
                                        }
                                        out.write(data, static_cast<std::streamsize>(size));
                                        if (!out) local = Status::IoError(file + ": write failed");
                                        return local.ok();
                                      });
      out.close();
      if (local.ok() && !out) local = Status::IoError(file + ": write failed");
      if (r) r->body = std::move(other);
      return r;
    });
  }

 private:
  // Sends (send(local) → httplib::Result) until an answer that is not the server's fault (not
  // 5xx or 429) comes, or gives up after options_.retry_seconds. A failure of our own that send
  // sets in local (the disk) ends the tries at once.
  template <typename Send>
  Result<Answer> with_retries(Send send) {
    const Clock::time_point give_up = Clock::now() + std::chrono::seconds(options_.retry_seconds);
    std::chrono::seconds wait(1);
    for (;;) {
      Status local = Status::Ok();
      httplib::Result r = send(local);
      if (!local.ok()) return local;
      std::string why;
      if (!r) {
        why = "cannot reach " + options_.server_url + " (" + httplib::to_string(r.error()) + ")";
      } else if (r->status >= 500 || r->status == 429) {
        why = "the server answered " + std::to_string(r->status);
      } else {
        return Answer{r->status, r->body};
      }
      if (Clock::now() + wait > give_up) return Status::IoError(why + "; giving up");
      std::cerr << "phri worker: " << why << "; retrying in " << wait.count() << " s\n";
      for (const Clock::time_point until = Clock::now() + wait; Clock::now() < until;) {
        if (interrupted_ && interrupted_->load()) {
          return Status::Cancelled("interrupted by a signal while retrying: " + why);
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
      wait = std::min(wait * 2, std::chrono::seconds(30));
    }
  }

  httplib::Result send(const std::string& method, const std::string& path, const std::string& body,
                       const std::string& type) {
    if (method == "GET") return client_.Get(path.c_str());
    if (method == "PUT") return client_.Put(path.c_str(), body, type.c_str());
    return client_.Post(path.c_str(), body, type.c_str());
  }

  httplib::Client client_;
  const WorkerOptions& options_;
  const std::atomic<bool>* interrupted_;
  const std::string prefix_;
};

// The server's refusal as a Status, with its message.
Status refusal(const std::string& what, const Answer& a) {
  std::string message = a.body;
  try {
    message = json::parse(a.body).at("error").at("message").get<std::string>();
  } catch (const std::exception&) {
  }
  const std::string text =
      what + ": the server answered " + std::to_string(a.status) + ": " + message;
  if (a.status == 409) return Status::FailedPrecondition(text);
  if (a.status == 404) return Status::NotFound(text);
  return Status::InvalidArgument(text);
}

// True when the server tells the worker to stop.
bool says_cancel(const Answer& a) {
  try {
    return json::parse(a.body).value("cancel", false);
  } catch (const std::exception&) {
    return false;
  }
}

class Worker {
 public:
  Worker(const WorkerOptions& o, const std::atomic<bool>* interrupted)
      : options_(o), session_(o, interrupted), interrupted_(interrupted) {}

  Status run(const std::string& work) {
    Result<Answer> start = session_.call("POST", "/start", "{}");
    if (!start.ok()) return start.status();
    if (start->status != 200) return refusal("starting the job", *start);
    json job = json::parse(start->body);
    // What a failure before training reports; the training's measure replaces it.
    provenance_ = this_binary("slurm");
    provenance_->threads = std::max(1, options_.threads);
    std::cerr << "phri worker: job " << options_.job_id << " ("
              << job["condition"].get<std::string>() << ", seed " << job["seed"] << ") on "
              << host() << "\n";

    Result<JobData> dataset = fetch_dataset(work);
    if (!dataset.ok()) return dataset.status();
    const std::string state_dir = (fs::path(work) / "state").string();
    Status s = fetch_state(state_dir);
    if (!s.ok()) return s;
    Result<TrainConfig> config = job_config(job["config"]);
    if (!config.ok()) return report_failure(config.status());
    Result<Flags> flags = parse_flags(job["condition"].get<std::string>());
    if (!flags.ok()) return report_failure(flags.status());

    const std::string checkpoint = (fs::path(work) / "model.safetensors").string();
    check_interrupted();
    // This process trains this job alone: its CPU time, every thread's, is the job's.
    const TrainingMeter meter(CpuClock::kProcess);
    Result<TrainOutcome> outcome = train_reporting(
        *dataset, *config, *flags, job["seed"].get<uint64_t>(), state_dir, checkpoint);
    provenance_ = meter.stop("slurm", std::max(1, options_.threads));
    if (!outcome.ok() && outcome.status().code() == Status::Code::kCancelled) {
      std::cerr << "phri worker: stopped: " << stop_reason_ << "\n";
      return report_error_;
    }
    if (!outcome.ok()) return report_failure(outcome.status());
    if (!report_error_.ok()) return report_error_;
    return report_result(*outcome, checkpoint);
  }

 private:
  static std::string host() {
    char name[256] = {0};
    ::gethostname(name, sizeof name - 1);
    return name;
  }

  // The job's dataset, unpacked into work and staged there one trajectory at a time.
  Result<JobData> fetch_dataset(const std::string& work) {
    // Downloaded to a file and unpacked from it: no copy of the whole dataset in memory.
    const std::string archive = (fs::path(work) / "dataset.tar").string();
    Result<Answer> tar = session_.download("/dataset", archive);
    if (!tar.ok()) return tar.status();
    if (tar->status != 200) return refusal("fetching the dataset", *tar);
    Result<std::string> folder =
        unpack_dataset_archive_file(archive, (fs::path(work) / "dataset").string());
    std::error_code ec;
    fs::remove(archive, ec);
    if (!folder.ok()) return folder.status();
    return stage_dataset_folder(*folder, work);
  }

  Status fetch_state(const std::string& state_dir) {
    Result<Answer> state = session_.call("GET", "/state");
    if (!state.ok()) return state.status();
    if (state->status == 404) return Status::Ok();  // nothing trained yet
    if (state->status != 200) return refusal("fetching the resume state", *state);
    Status s = make_dirs(state_dir);
    if (!s.ok()) return s;
    std::cerr << "phri worker: resuming from the state the server holds\n";
    return write_file_atomic((fs::path(state_dir) / kResumeStateFile).string(), state->body);
  }

  // Stops training at the next step, for the reason given.
  void stop(const std::string& why, const Status& error = Status::Ok()) {
    if (stop_.exchange(true)) return;
    stop_reason_ = why;
    report_error_ = error;
  }

  // Stops when told to from outside.
  void check_interrupted() {
    if (interrupted_ && interrupted_->load()) {
      stop("interrupted by a signal",
           Status::Cancelled("interrupted by a signal before job " +
                             std::to_string(options_.job_id) + " ended"));
    }
  }

  // An answer to a report: go on, or stop because the server says so or refuses.
  void check_report(const std::string& what, const Result<Answer>& a) {
    if (!a.ok()) return stop("the server is unreachable", a.status());
    if (a->status == 401 || a->status == 409) {
      return stop("the server took the job back (" + std::to_string(a->status) + ")");
    }
    if (a->status >= 400) return stop(what + " refused", refusal(what, *a));
    if (says_cancel(*a)) stop("the job was cancelled");
  }

  Result<TrainOutcome> train_reporting(const JobData& dataset, const TrainConfig& config,
                                       const Flags& flags, uint64_t seed,
                                       const std::string& state_dir,
                                       const std::string& checkpoint) {
    const double per_epoch = epoch_sample_steps(dataset);
    Clock::time_point last = Clock::now();
    double unreported = 0;
    TrainHooks hooks;
    hooks.cancel = &stop_;
    hooks.state_dir = state_dir;
    hooks.resume = true;
    hooks.checkpoint_path = checkpoint;
    hooks.best_checkpoint_path = best_beside(checkpoint);
    hooks.threads = options_.threads;
    hooks.on_progress = [&](int epoch, long step, long steps_per_epoch, double) {
      check_interrupted();
      if (steps_per_epoch > 0) unreported += per_epoch / static_cast<double>(steps_per_epoch);
      if (Clock::now() - last < kProgressPeriod) return;
      last = Clock::now();
      const double progress =
          job_progress(epochs_trained(epoch, step, steps_per_epoch), config.epochs);
      const json body = {{"progress", progress}, {"sample_steps", unreported}};
      unreported = 0;
      check_report("progress", session_.call("POST", "/progress", body.dump()));
    };
    hooks.on_epoch = [&](const EpochRecord& record) {
      Result<std::string> state = read_file((fs::path(state_dir) / kResumeStateFile).string());
      if (!state.ok()) return stop("cannot read the resume state", state.status());
      Result<Answer> put = session_.call("PUT", "/state", *state, "application/octet-stream");
      check_report("the resume state", put);
      if (stop_) return;
      const double progress = job_progress(record.epoch, config.epochs);
      check_report("epoch " + std::to_string(record.epoch),
                   session_.call("POST", "/epochs", epoch_report_json(record, progress).dump()));
      std::cerr << "phri worker: epoch " << record.epoch << "/" << config.epochs << " loss "
                << record.loss << "\n";
    };
    return train(dataset, config, flags, seed, hooks);
  }

  // The best epoch's checkpoint, written beside the last one.
  static std::string best_beside(const std::string& checkpoint) {
    return (fs::path(checkpoint).parent_path() / "best.safetensors").string();
  }

  // Sends one checkpoint file to the route (relative to the job's worker routes).
  Status send_checkpoint(const std::string& path, const std::string& route, const char* what) {
    Result<std::string> bytes = read_file(path);
    if (!bytes.ok()) return report_failure(bytes.status());
    Result<Answer> put = session_.call("PUT", route, *bytes, "application/octet-stream");
    if (!put.ok()) return put.status();
    if (put->status != 204) return refusal(what, *put);
    return Status::Ok();
  }

  Status report_result(const TrainOutcome& outcome, const std::string& checkpoint) {
    Status sent = send_checkpoint(checkpoint, "/checkpoint", "sending the checkpoint");
    if (!sent.ok()) return sent;
    sent = send_checkpoint(best_beside(checkpoint), "/best-checkpoint",
                           "sending the best epoch's checkpoint");
    if (!sent.ok()) return sent;
    json result = result_json(outcome);
    if (provenance_) result["provenance"] = to_json(*provenance_);
    Result<Answer> done = session_.call("POST", "/finish", result.dump());
    if (!done.ok()) return done.status();
    if (done->status != 200) return refusal("sending the result", *done);
    std::cerr << "phri worker: job " << options_.job_id << " succeeded\n";
    return Status::Ok();
  }

  // Tells the server the job failed, then returns the failure.
  Status report_failure(const Status& failure) {
    json body = {{"error", failure.message()}};
    if (provenance_) body["provenance"] = to_json(*provenance_);
    Result<Answer> a = session_.call("POST", "/fail", body.dump());
    if (!a.ok())
      std::cerr << "phri worker: cannot report the failure: " << a.status().message() << "\n";
    return failure;
  }

  const WorkerOptions& options_;
  Session session_;
  const std::atomic<bool>* interrupted_;
  std::atomic<bool> stop_{false};
  std::string stop_reason_;
  Status report_error_;
  std::optional<JobProvenance> provenance_;  // once the job has started
};

// False once process pid has ended (a zombie, ended but not yet reaped, counts as ended); true
// while it runs or when that cannot be told (another user's process).
bool process_running(pid_t pid) {
  if (::kill(pid, 0) != 0 && errno == ESRCH) return false;
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string stat;
  std::getline(in, stat);
  const size_t name_end = stat.rfind(')');  // the state follows the (name)
  if (name_end == std::string::npos || name_end + 2 >= stat.size()) return true;
  const char state = stat[name_end + 2];
  return state != 'Z' && state != 'X';
}

// Removes the work folders an earlier worker of the same job left under tmp when it was
// killed outright (SIGKILL, the out-of-memory killer): those named for a process that is gone.
void remove_orphaned_work_folders(const fs::path& tmp, int64_t job_id) {
  const std::string prefix = kWorkFolderPrefix + std::to_string(job_id) + "-";
  std::error_code ec;
  for (fs::directory_iterator it(tmp, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const char* first = name.data() + prefix.size();
    const char* last = name.data() + name.size();
    pid_t pid = 0;
    const auto [stop, error] = std::from_chars(first, last, pid);
    if (first == last || error != std::errc() || stop != last || pid <= 0) continue;
    if (pid == ::getpid() || process_running(pid)) continue;
    std::cerr << "phri worker: removing " << it->path().string()
              << ", left by an earlier worker of this job\n";
    remove_all(it->path().string());
  }
}

}  // namespace

Status run_worker(const WorkerOptions& options, const std::atomic<bool>* interrupted) {
  std::string work = options.work_dir;
  if (work.empty()) {
    const char* tmp = std::getenv("TMPDIR");
    const fs::path root = tmp && *tmp ? tmp : "/tmp";
    remove_orphaned_work_folders(root, options.job_id);
    work = (root /
            (kWorkFolderPrefix + std::to_string(options.job_id) + "-" + std::to_string(::getpid())))
               .string();
  }
  std::error_code ec;
  if (fs::exists(work, ec)) {
    return Status::InvalidArgument("the work folder " + work + " exists already")
        .with_field("work-dir");
  }
  Status s = make_dirs(work);
  if (!s.ok()) return s;
  Worker worker(options, interrupted);
  Status result;
  try {
    result = worker.run(work);
  } catch (const std::exception& e) {
    result = Status::Internal(std::string("the worker failed: ") + e.what());
  }
  remove_all(work);
  return result;
}

}  // namespace phri::server
