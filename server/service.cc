#include "service.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <functional>
#include <iostream>
#include <sstream>
#include <thread>

#include "api/json_shapes.h"
#include "phri/file_io.h"
#include "phri/rope_simulator.h"
#include "phri/train_config.h"
#include "store/clock.h"

namespace phri::server {
namespace {

namespace fs = std::filesystem;

std::string url_host(const std::string& host) {
  return host.find(':') != std::string::npos ? "[" + host + "]" : host;
}

// The address workers on other machines use: this host's name when listening on every address.
std::string server_url(const ServiceOptions& options, int port) {
  std::string host = options.host;
  if (host == "0.0.0.0" || host == "::" || host.empty()) {
    char name[256] = {0};
    host = ::gethostname(name, sizeof name - 1) == 0 ? name : "localhost";
  }
  return "http://" + url_host(host) + ":" + std::to_string(port);
}

Result<std::unique_ptr<JobExecutor>> make_executor(Store& store, DatasetLibrary& datasets,
                                                   Telemetry& telemetry,
                                                   const ServiceOptions& options, int port) {
  if (options.executor == "local") {
    Executor::Options exec;
    exec.slots = options.slots;
    exec.data_dir = options.data_dir;
    return std::unique_ptr<JobExecutor>(
        std::make_unique<Executor>(store, datasets, telemetry, exec));
  }
  if (options.executor != "slurm") {
    return Status::InvalidArgument("unknown executor \"" + options.executor +
                                   "\" (expected local or slurm)")
        .with_field("executor");
  }
  SlurmOptions slurm = options.slurm;
  slurm.data_dir = options.data_dir;
  if (slurm.server_url.empty()) slurm.server_url = server_url(options, port);
  if (slurm.worker_binary.empty()) {
    std::error_code ec;
    slurm.worker_binary = fs::read_symlink("/proc/self/exe", ec).string();
    if (ec) return Status::IoError("cannot tell where this phri binary is: " + ec.message());
  }
  return std::unique_ptr<JobExecutor>(std::make_unique<SlurmExecutor>(store, slurm));
}

// A data folder phri cannot write is refused at start rather than served half-working: every
// job, dataset and request log needs to write there. A file is created and removed in each
// folder phri writes to (as root, permissions alone would not tell).
Status check_writable(const std::string& data_dir) {
  for (const char* sub : {"", "datasets", "jobs", "tmp"}) {
    const fs::path dir = fs::path(data_dir) / sub;
    const std::string probe = (dir / (".phri-write-check-" + std::to_string(::getpid()))).string();
    const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    if (fd < 0) {
      return Status::FailedPrecondition(
          "the data folder " + data_dir + " is not writable (" + dir.string() + ": " +
          std::strerror(errno) +
          "): phri serve keeps its database, datasets and jobs there; give --data a writable "
          "folder, or fix its permissions or mount");
    }
    ::close(fd);
    ::unlink(probe.c_str());
  }
  return Status::Ok();
}

// Folders under dir named by the id of a row that is gone (a delete that stopped between its
// commit and the folder's removal, or an insert that stopped before its commit) are removed;
// anything else there is left as it is. exists: whether the row is there (an error: it is).
void remove_orphan_folders(const fs::path& dir, const std::function<Status(int64_t)>& exists,
                           const char* what) {
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.empty() || name.size() > 18 ||
        name.find_first_not_of("0123456789") != std::string::npos || !e.is_directory(ec)) {
      continue;
    }
    const Status row = exists(std::stoll(name));
    if (row.ok() || row.code() != Status::Code::kNotFound) continue;
    fs::remove_all(e.path(), ec);
    std::cerr << "phri: removed " << e.path().string() << " (its " << what << " was deleted)\n";
  }
}

void remove_orphan_folders(Store& store, const std::string& data_dir) {
  remove_orphan_folders(
      fs::path(data_dir) / "jobs", [&](int64_t id) { return store.job(id).status(); }, "job");
  remove_orphan_folders(
      fs::path(data_dir) / "datasets", [&](int64_t id) { return store.dataset(id).status(); },
      "dataset");
}

}  // namespace

bool is_loopback(const std::string& host) {
  if (host == "localhost" || host == "::1" || host == "[::1]") return true;
  // 127.a.b.c with numeric parts.
  if (host.rfind("127.", 0) != 0) return false;
  int dots = 0;
  for (char c : host) {
    if (c == '.') {
      ++dots;
    } else if (c < '0' || c > '9') {
      return false;
    }
  }
  return dots == 3;
}

namespace {

GuardOptions guard_options(const ServiceOptions& options, Telemetry& telemetry) {
  GuardOptions guard;
  guard.on_refusal = [&telemetry](int status, const std::string& code) {
    telemetry.observe_intake_refusal(status, code);
  };
  guard.threads = options.http_threads;
  guard.request_timeout_s = options.request_timeout_s;
  guard.read_timeout_s = options.read_timeout_s;
  return guard;
}

// A read token is a second secret beside the token, never one alone or the same.
Status check_read_token(const ServiceOptions& options) {
  if (options.read_token.empty()) return Status::Ok();
  if (options.token.empty()) {
    return Status::InvalidArgument("--read-token needs --token (or PHRI_TOKEN) beside it")
        .with_field("read-token");
  }
  if (options.read_token == options.token) {
    return Status::InvalidArgument("--read-token must differ from the token")
        .with_field("read-token");
  }
  if (options.public_read) {
    return Status::InvalidArgument("--read-token is pointless with --public-read (reads are open)")
        .with_field("read-token");
  }
  return Status::Ok();
}

// What the start line says about access: nothing without a token.
std::string access_summary(const ServiceOptions& options) {
  if (options.token.empty()) return "";
  std::string out = options.public_read
                        ? ", token required for changes, reads open to anyone (--public-read)"
                        : ", token required for reads and changes";
  if (!options.read_token.empty()) out += ", read-only token for reads";
  if (options.metrics_open && !options.public_read) out += ", /metrics open (--metrics-open)";
  return out;
}

}  // namespace

Service::Service(const ServiceOptions& options)
    : options_(options), http_(guard_options(options, telemetry_)) {}

Service::~Service() {
  if (executor_) executor_->shutdown();
  if (lock_fd_ >= 0) ::close(lock_fd_);
}

Result<std::unique_ptr<Service>> Service::open(const ServiceOptions& options) {
  if (!is_loopback(options.host) && options.token.empty()) {
    return Status::InvalidArgument("refusing to listen on " + options.host +
                                   " without a token: beyond loopback every client could start "
                                   "and cancel jobs (give --token or PHRI_TOKEN)")
        .with_field("host");
  }
  if (Status s = check_read_token(options); !s.ok()) return s;
  if (options.slots < 1) return Status::InvalidArgument("--jobs must be at least 1");
  std::unique_ptr<Service> service(new Service(options));
  for (const char* sub : {"", "datasets", "jobs", "tmp"}) {
    Status s = make_dirs((fs::path(options.data_dir) / sub).string());
    if (!s.ok()) return s;
  }
  Status writable = check_writable(options.data_dir);
  if (!writable.ok()) return writable;
  const std::string lock = (fs::path(options.data_dir) / "phri.lock").string();
  service->lock_fd_ = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (service->lock_fd_ < 0) {
    return Status::IoError(lock + ": cannot open: " + std::strerror(errno));
  }
  if (::flock(service->lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    return Status::FailedPrecondition("another phri serve is using the data folder " +
                                      options.data_dir);
  }
  Result<std::vector<Migration>> migrations = load_migrations(options.migrations_dir);
  if (!migrations.ok()) return migrations.status();
  Result<std::unique_ptr<Store>> store =
      Store::open((fs::path(options.data_dir) / "phri.db").string(), *migrations);
  if (!store.ok()) return store.status();
  service->store_ = std::move(*store);
  service->datasets_ = std::make_unique<DatasetLibrary>(*service->store_, options.data_dir);
  Status s = service->datasets_->clear_temp();
  if (!s.ok()) return s;
  remove_orphan_folders(*service->store_, options.data_dir);
  if (options.port == 0) {
    service->port_ = service->http_.bind_to_any_port(options.host);
  } else if (service->http_.bind_to_port(options.host, options.port)) {
    service->port_ = options.port;
  } else {
    service->port_ = -1;
  }
  if (service->port_ <= 0) {
    return Status::IoError("cannot listen on " + options.host + ":" + std::to_string(options.port) +
                           " (in use, or not an address here)");
  }
  Result<std::unique_ptr<JobExecutor>> executor = make_executor(
      *service->store_, *service->datasets_, service->telemetry_, options, service->port_);
  if (!executor.ok()) return executor.status();
  service->executor_ = std::move(*executor);
  ApiOptions api;
  api.token = options.token;
  api.read_token = options.read_token;
  api.public_read = options.public_read;
  api.metrics_open = options.metrics_open;
  api.web_dir = options.web_dir;
  api.data_dir = options.data_dir;
  api.max_upload_bytes = options.max_upload_bytes;
  api.read_timeout_s = options.read_timeout_s;
  api.max_queued_jobs = options.max_queued_jobs;
  service->api_ = std::make_unique<Api>(*service->store_, *service->datasets_, *service->executor_,
                                        service->telemetry_, api);
  service->api_->install(service->http_);
  return service;
}

Status Service::seed_demo() {
  Result<Listing<DatasetRecord>> existing = store_->datasets(Page{1, 0});
  if (!existing.ok()) return existing.status();
  if (existing->total > 0) return Status::Ok();
  std::cerr << "phri: empty data folder: simulating the default dataset (seed 1, 11/3/3 per "
               "condition, 900 steps)\n";
  SimulationOptions sim;
  Result<Dataset> dataset = simulate_rope_dataset(sim);
  if (!dataset.ok()) return dataset.status();
  Result<DatasetRecord> record = datasets_->add(*dataset, "simulator", to_json(sim));
  if (!record.ok()) return record.status();
  Result<TrainConfig> config = preset_config("quick");
  if (!config.ok()) return config.status();
  NewSweep sweep;
  sweep.name = "quick demo";
  sweep.dataset_id = record->id;
  sweep.preset = "quick";
  sweep.config = to_json(*config);
  sweep.overrides = nlohmann::json::object();
  sweep.conditions = all_conditions();
  for (int s = 0; s < preset_num_seeds("quick"); ++s) sweep.seeds.push_back(s);
  sweep.created_at = unix_now();
  Result<CreatedSweep> created = store_->create_sweep(sweep);
  if (!created.ok()) return created.status();
  std::cerr << "phri: queued sweep " << created->sweep.id << " (quick preset, "
            << created->jobs.size() << " jobs) on dataset " << record->id << "\n";
  executor_->notify();
  return Status::Ok();
}

Status Service::run() {
  Status s = executor_->start();
  if (!s.ok()) return s;
  if (options_.demo && !stop_requested_) {
    s = seed_demo();
    if (!s.ok()) std::cerr << "phri: demo not seeded: " << s.message() << "\n";
  }
  if (!stop_requested_) {
    // One write: whoever watches the log (the tests) never sees the line without its port.
    std::ostringstream line;
    line << "phri: listening on http://" << url_host(options_.host) << ":" << port_ << "/ (data "
         << options_.data_dir << ", " << executor_->kind() << " executor, " << executor_->slots()
         << " job slot" << (executor_->slots() == 1 ? "" : "s") << access_summary(options_)
         << ")\n";
    std::cerr << line.str() << std::flush;
    http_.serve();
  }
  serving_done_ = true;
  std::cerr << "phri: stopping: running jobs go back to the queue\n";
  executor_->shutdown();
  std::cerr << "phri: stopped" << std::endl;
  return Status::Ok();
}

void Service::stop() {
  stop_requested_ = true;
  // httplib's stop() does nothing before listening has begun: wait for one or the other.
  while (!http_.is_running() && !serving_done_) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  http_.stop();
}

}  // namespace phri::server
