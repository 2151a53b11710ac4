// Faults of the machine under the real binary: a full disk while a job trains and a dataset is
// created, a data folder phri cannot write, a database file that is not one (garbage, text,
// truncated), and a damaged checkpoint or resume state. Each ends in a clear error (log and
// API) and costs nothing already stored.
//
// The full disk is a small tmpfs mounted over the data folder, filled by the test; the read-only
// folder is a read-only bind mount. Both need mounts, made in a private mount namespace of this
// test process (so they vanish with it); where mounting is not permitted they are skipped,
// naming why. A file size limit (RLIMIT_FSIZE) was the fallback considered, but it fails only
// writes past an offset, not the database and the artifacts alike as a full disk does.
#include <gtest/gtest.h>
#include <sched.h>
#include <sqlite3.h>
#include <sys/mount.h>
#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <random>

#include "server_harness.h"

namespace phri::testing {
namespace {

std::string read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void write_bytes(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
}

// Mounts made by this process stay inside it: a private mount namespace, entered once.
// Empty when mounting works here, else why not.
std::string private_mounts() {
  static const std::string why = [] {
    if (::unshare(CLONE_NEWNS) != 0) {
      return std::string("cannot enter a private mount namespace (") + std::strerror(errno) +
             "): mounting needs root with CAP_SYS_ADMIN";
    }
    if (::mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0) {
      return std::string("cannot make mounts private (") + std::strerror(errno) + ")";
    }
    return std::string();
  }();
  return why;
}

// A mount over `target`, undone when it goes out of scope.
class Mount {
 public:
  Mount(const std::string& source, const fs::path& target, const char* type, unsigned long flags,
        const std::string& options)
      : target_(target) {
    fs::create_directories(target);
    if (::mount(source.c_str(), target.c_str(), type, flags,
                options.empty() ? nullptr : options.c_str()) != 0) {
      error_ = std::strerror(errno);
    }
  }
  ~Mount() {
    if (error_.empty()) ::umount2(target_.c_str(), MNT_DETACH);
  }
  // Empty when mounted.
  const std::string& error() const { return error_; }

 private:
  fs::path target_;
  std::string error_;
};

// Writes `path` until the file system refuses more bytes. Returns the bytes written.
size_t fill_disk(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) return 0;
  size_t total = 0;
  std::string chunk(1 << 20, 'x');
  for (size_t size : {size_t{1} << 20, size_t{4096}, size_t{1}}) {
    while (true) {
      const ssize_t n = ::write(fd, chunk.data(), size);
      if (n <= 0) break;
      total += static_cast<size_t>(n);
    }
  }
  ::fsync(fd);
  ::close(fd);
  return total;
}

// PRAGMA integrity_check of a database file ("ok" when sound).
std::string integrity(const fs::path& db_path) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    sqlite3_close(db);
    return "cannot open";
  }
  sqlite3_stmt* st = nullptr;
  std::string out;
  if (sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &st, nullptr) == SQLITE_OK) {
    while (sqlite3_step(st) == SQLITE_ROW) {
      out += reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
    }
  } else {
    out = sqlite3_errmsg(db);
  }
  sqlite3_finalize(st);
  sqlite3_close(db);
  return out;
}

json sweep_body(int64_t dataset, int epochs, const std::string& condition = "+D+A+C") {
  return {{"dataset_id", dataset},
          {"preset", "smoke"},
          {"conditions", {condition}},
          {"seeds", {0}},
          {"config", {{"epochs", epochs}}}};
}

std::string first_job(const Reply& sweep) {
  return "/api/v1/jobs/" + std::to_string(sweep.parsed()["jobs"][0].get<int64_t>());
}

// A dataset and one smoke job trained to the end. Returns the job's path.
std::string trained_job(const ServerProcess& server, int epochs) {
  Reply d = server.post("/api/v1/datasets", tiny_dataset(60));
  EXPECT_EQ(d.status, 201) << d.body;
  Reply s = server.post("/api/v1/sweeps", sweep_body(d.parsed()["id"].get<int64_t>(), epochs));
  EXPECT_EQ(s.status, 201) << s.body;
  const std::string job = first_job(s);
  EXPECT_TRUE(server.wait_for(job, [](const json& j) { return is_final_state(j["state"]); }));
  EXPECT_EQ(server.get(job).parsed()["state"], "succeeded") << server.get(job).body;
  return job;
}

bool log_has(const ServerProcess& server, const std::vector<std::string>& parts,
             double timeout_s = 20) {
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<int>(timeout_s * 1000 * slowdown()));
  while (std::chrono::steady_clock::now() < deadline) {
    const std::string log = server.log();
    std::istringstream lines(log);
    std::string line;
    while (std::getline(lines, line)) {
      bool all = true;
      for (const std::string& p : parts) all = all && line.find(p) != std::string::npos;
      if (all) return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

TEST(Faults, FullDiskFailsTheJobAndTheDatasetAndDamagesNothing) {
  // Needs root (CAP_SYS_ADMIN) for the tmpfs; CI runs as root.
  if (std::string why = private_mounts(); !why.empty()) GTEST_SKIP() << why;
  ScratchDir dir("faults-full");
  const fs::path data = dir.path() / "data";
  Mount disk("tmpfs", data, "tmpfs", 0, "size=48m");
  if (!disk.error().empty()) GTEST_SKIP() << "cannot mount a tmpfs: " << disk.error();
  ServerProcess server(data, {"--jobs", "1"});
  ASSERT_TRUE(server.start()) << server.log();
  const std::string done = trained_job(server, 2);
  const json done_job = server.get(done).parsed();
  const std::string done_metrics = server.get(done + "/metrics").body;
  const std::string done_etag = server.get(done + "/checkpoint").header("ETag");
  ASSERT_FALSE(done_etag.empty());

  // The undisturbed run of the job the full disk will cut short, for its numbers.
  const int epochs = 60;
  const json body = sweep_body(done_job["dataset_id"], epochs, "-D-A-C");
  Reply r = server.post("/api/v1/sweeps", body);
  ASSERT_EQ(r.status, 201);
  const std::string reference = first_job(r);
  ASSERT_TRUE(server.wait_for(reference, [](const json& j) { return is_final_state(j["state"]); }));
  const json reference_metrics = server.get(reference + "/metrics").parsed();

  Reply s = server.post("/api/v1/sweeps", body);
  ASSERT_EQ(s.status, 201);
  const std::string job = first_job(s);
  const std::string job_id = job.substr(job.rfind('/') + 1);
  ASSERT_TRUE(server.wait_for(
      job, [](const json& j) { return j["state"] == "running" && j["epoch"] >= 1; }));

  const fs::path filler = data / "filler";
  const auto filled = std::chrono::steady_clock::now();
  ASSERT_GT(fill_disk(filler), 0u);
  // The job cannot save its next epoch: it stops, saying why, in the log.
  EXPECT_TRUE(log_has(server, {"job " + job_id + " failed", "No space left on device"}))
      << server.log();
  std::cout << "full disk: the job's failure was logged "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - filled).count()
            << " s after the disk filled" << std::endl;
  // Reads keep working and show what was stored before.
  EXPECT_EQ(server.get("/api/v1/health").status, 200);
  EXPECT_EQ(server.get(done).parsed(), done_job);
  EXPECT_EQ(server.get(done + "/metrics").body, done_metrics);
  EXPECT_EQ(server.get(done + "/checkpoint").status, 200);
  // A new dataset cannot be stored: 507 with the reason, and nothing half-written stays.
  Reply full = server.post("/api/v1/datasets", tiny_dataset(60, 2));
  EXPECT_EQ(full.status, 507) << full.body;
  EXPECT_EQ(full.parsed()["error"]["code"], "insufficient_storage") << full.body;
  const std::string message = full.parsed()["error"]["message"].get<std::string>();
  EXPECT_TRUE(message.find("No space left on device") != std::string::npos ||
              message.find("disk is full") != std::string::npos)
      << message;
  // Nor an imported one: its upload cannot be written.
  Reply upload = server.request("POST", "/api/v1/datasets/import", std::string(256 << 10, 'x'),
                                "application/gzip");
  EXPECT_EQ(upload.status, 507) << upload.body;
  EXPECT_NE(upload.body.find("No space left on device"), std::string::npos) << upload.body;
  EXPECT_TRUE(!fs::exists(data / "tmp") || fs::is_empty(data / "tmp"));
  EXPECT_EQ(server.get("/api/v1/datasets").parsed()["total"], 1);
  // A new sweep is a write to the database: stored (room left in its log) or 507, never another
  // 5xx.
  Reply sweep = server.post("/api/v1/sweeps", body);
  EXPECT_TRUE(sweep.status == 201 || sweep.status == 507) << sweep.body;
  if (sweep.status == 507) {
    EXPECT_EQ(sweep.parsed()["error"]["code"], "insufficient_storage");
  }
  if (sweep.status == 201) {
    ASSERT_EQ(
        server
            .request("POST", "/api/v1/sweeps/" +
                                 std::to_string(sweep.parsed()["id"].get<int64_t>()) + "/cancel")
            .status,
        200);
  }

  // Space again: the job's end is recorded, with the disk error, and new work is accepted.
  fs::remove(filler);
  ASSERT_TRUE(server.wait_for(job, [](const json& j) { return j["state"] == "failed"; }))
      << server.get(job).body << server.log();
  EXPECT_NE(server.get(job).parsed()["error"].get<std::string>().find("No space left on device"),
            std::string::npos)
      << server.get(job).body;
  EXPECT_EQ(server.post("/api/v1/datasets", tiny_dataset(60, 2)).status, 201);
  // Retried with room again, the job trains from the start to the undisturbed run's numbers.
  const auto freed = std::chrono::steady_clock::now();
  ASSERT_EQ(server.request("POST", job + "/retry").status, 200);
  ASSERT_TRUE(server.wait_for(job, [](const json& j) { return is_final_state(j["state"]); }));
  std::cout << "full disk: the retried job finished "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - freed).count()
            << " s after it was retried" << std::endl;
  EXPECT_EQ(server.get(job).parsed()["state"], "succeeded") << server.get(job).body;
  EXPECT_EQ(numbers(server.get(job + "/metrics").parsed()), numbers(reference_metrics));
  EXPECT_EQ(server.get(job + "/checkpoint").header("ETag"),
            server.get(reference + "/checkpoint").header("ETag"));
  EXPECT_EQ(server.terminate(), 0) << server.log();
  EXPECT_EQ(integrity(data / "phri.db"), "ok");

  ASSERT_TRUE(server.start()) << server.log();
  EXPECT_EQ(server.get(done).parsed(), done_job);
  EXPECT_EQ(server.get(done + "/metrics").body, done_metrics);
  Reply checkpoint = server.get(done + "/checkpoint");
  EXPECT_EQ(checkpoint.status, 200);
  EXPECT_EQ(checkpoint.header("ETag"), done_etag);
}

TEST(Faults, ReadOnlyDataFolderIsRefusedAtStart) {
  ScratchDir dir("faults-readonly");
  const fs::path data = dir.path() / "data";
  {
    ServerProcess first(data);
    ASSERT_TRUE(first.start()) << first.log();
    ASSERT_EQ(first.post("/api/v1/datasets", tiny_dataset(60)).status, 201);
    ASSERT_EQ(first.terminate(), 0);
  }
  const std::string before = read_bytes(data / "phri.db");
  std::unique_ptr<Mount> read_only;
  if (::geteuid() != 0) {
    // Permissions bind a user other than root.
    for (const auto& entry : fs::recursive_directory_iterator(data)) {
      fs::permissions(entry.path(),
                      fs::perms::owner_write | fs::perms::group_write | fs::perms::others_write,
                      fs::perm_options::remove);
    }
    fs::permissions(data, fs::perms::owner_write | fs::perms::group_write | fs::perms::others_write,
                    fs::perm_options::remove);
  } else {
    // Root writes through permissions: a read-only bind mount of the folder instead.
    if (std::string why = private_mounts(); !why.empty()) {
      GTEST_SKIP() << "as root only a read-only mount makes the folder unwritable: " << why;
    }
    read_only = std::make_unique<Mount>(data.string(), data, nullptr, MS_BIND, "");
    if (!read_only->error().empty()) GTEST_SKIP() << "bind mount: " << read_only->error();
    if (::mount(nullptr, data.c_str(), nullptr, MS_REMOUNT | MS_BIND | MS_RDONLY, nullptr) != 0) {
      GTEST_SKIP() << "cannot remount read-only: " << std::strerror(errno);
    }
  }
  ServerProcess server(data);
  EXPECT_FALSE(server.start());
  EXPECT_EQ(server.wait_exit(), 1) << server.log();
  const std::string log = server.log();
  EXPECT_NE(log.find("phri: the data folder " + data.string() + " is not writable"),
            std::string::npos)
      << log;
  EXPECT_EQ(std::count(log.begin(), log.end(), '\n'), 1) << log;  // one line
  read_only.reset();
  if (::geteuid() != 0) {
    fs::permissions(data, fs::perms::owner_write, fs::perm_options::add);
    for (const auto& entry : fs::recursive_directory_iterator(data)) {
      fs::permissions(entry.path(), fs::perms::owner_write, fs::perm_options::add);
    }
  }
  EXPECT_EQ(read_bytes(data / "phri.db"), before);
}

TEST(Faults, CorruptDatabaseIsRefusedAndLeftUnchanged) {
  ScratchDir dir("faults-corrupt-db");
  const fs::path good_data = dir.path() / "good";
  {
    ServerProcess first(good_data, {"--jobs", "1"});
    ASSERT_TRUE(first.start()) << first.log();
    trained_job(first, 1);
    ASSERT_EQ(first.terminate(), 0);
  }
  const std::string good = read_bytes(good_data / "phri.db");
  ASSERT_GT(good.size(), 4u * 4096);
  std::string garbage(8192, '\0');
  std::mt19937 rng(7);
  for (char& c : garbage) c = static_cast<char>(rng());
  std::string text;
  for (int i = 0; i < 100; ++i) text += "this is not a database\n";
  const size_t half = good.size() / 2 / 4096 * 4096;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"garbage", garbage},
      {"text", text},
      {"truncated inside a page", good.substr(0, half + 1000)},
      {"truncated at a page", good.substr(0, half)},
      {"damaged pages", good.substr(0, 4096) + std::string(good.size() - 4096, '\x5a')},
  };
  for (size_t i = 0; i < cases.size(); ++i) {
    const auto& [name, bytes] = cases[i];
    SCOPED_TRACE(name);
    const fs::path data = dir.path() / ("data-" + std::to_string(i));
    fs::create_directories(data);
    write_bytes(data / "phri.db", bytes);
    ServerProcess server(data);
    EXPECT_FALSE(server.start());
    EXPECT_EQ(server.wait_exit(), 1) << server.log();
    const std::string log = server.log();
    EXPECT_NE(log.find("phri: " + (data / "phri.db").string() + " is not a usable phri database"),
              std::string::npos)
        << log;
    EXPECT_NE(log.find("left unchanged"), std::string::npos) << log;
    EXPECT_EQ(read_bytes(data / "phri.db"), bytes);
  }
}

TEST(Faults, DamagedCheckpointIsNotServed) {
  ScratchDir dir("faults-checkpoint");
  const fs::path data = dir.path() / "data";
  ServerProcess server(data, {"--jobs", "1"});
  ASSERT_TRUE(server.start()) << server.log();
  const std::string job = trained_job(server, 2);
  const std::string id = job.substr(job.rfind('/') + 1);
  Reply good = server.get(job + "/checkpoint");
  ASSERT_EQ(good.status, 200);
  const fs::path file = data / "jobs" / id / "model.safetensors";
  const std::string bytes = read_bytes(file);
  ASSERT_EQ(bytes, good.body);

  std::string flipped = bytes;
  flipped[flipped.size() / 2] ^= 0x01;
  const std::string open_loop = job + "/open-loop?trajectory=0&start=5&horizon=5";
  ASSERT_EQ(server.get(open_loop).status, 200);
  for (const std::string& damaged : {bytes.substr(0, bytes.size() / 2), flipped}) {
    write_bytes(file, damaged);
    Reply r = server.get(job + "/checkpoint");
    EXPECT_EQ(r.status, 410) << r.body;
    EXPECT_EQ(r.parsed()["error"]["code"], "corrupt_file") << r.body;
    EXPECT_NE(r.body.find("job " + id + "'s checkpoint"), std::string::npos) << r.body;
    EXPECT_EQ(server.get(job + "/checkpoint", {{"If-None-Match", good.header("ETag")}}).status,
              410);
    // The route that loads the model says why it cannot, instead of failing inside the load.
    Reply ol = server.get(open_loop);
    EXPECT_EQ(ol.status, 410) << ol.body;
    EXPECT_EQ(ol.parsed()["error"]["code"], "corrupt_file") << ol.body;
    // Everything else about the job still reads.
    EXPECT_EQ(server.get(job).status, 200);
    EXPECT_EQ(server.get(job + "/metrics").status, 200);
    EXPECT_EQ(server.get(job + "/latent").status, 200);
  }
  fs::remove(file);
  Reply missing = server.get(job + "/checkpoint");
  EXPECT_EQ(missing.status, 410) << missing.body;
  EXPECT_EQ(missing.parsed()["error"]["code"], "missing_file") << missing.body;
  EXPECT_NE(missing.body.find("is missing"), std::string::npos) << missing.body;
  EXPECT_EQ(server.get(open_loop).parsed()["error"]["code"], "missing_file");
  EXPECT_EQ(server.get(job + "/metrics").status, 200);
  EXPECT_TRUE(log_has(server, {"job " + id + "'s checkpoint", "no longer matches"}, 1));
  write_bytes(file, bytes);
  Reply again = server.get(job + "/checkpoint");
  EXPECT_EQ(again.status, 200);
  EXPECT_EQ(again.header("ETag"), good.header("ETag"));
  EXPECT_EQ(again.body, bytes);
}

TEST(Faults, TruncatedDatasetFileIsMarkedDamagedAndRefused) {
  ScratchDir dir("faults-dataset");
  const fs::path data = dir.path() / "data";
  ServerProcess server(data, {"--jobs", "1"});
  ASSERT_TRUE(server.start()) << server.log();
  Reply d = server.post("/api/v1/datasets", tiny_dataset(60));
  ASSERT_EQ(d.status, 201) << d.body;
  const int64_t id = d.parsed()["id"].get<int64_t>();
  const std::string path = "/api/v1/datasets/" + std::to_string(id);
  ASSERT_EQ(server.get(path + "/trajectories/1").status, 200);
  EXPECT_FALSE(server.get(path).parsed().contains("damaged"));
  const json listed = server.get(path + "/trajectories?limit=1").parsed();
  const fs::path csv =
      data / "datasets" / std::to_string(id) / listed["items"][0]["file"].get<std::string>();
  // Cut inside a row: the last line keeps fewer values than the header names.
  const std::string bytes = read_bytes(csv);
  write_bytes(csv, bytes.substr(0, bytes.find(',', bytes.size() / 2) + 1));

  Reply t = server.get(path + "/trajectories/0");
  EXPECT_EQ(t.status, 409) << t.body;
  EXPECT_NE(t.body.find("dataset " + std::to_string(id) + " is damaged"), std::string::npos)
      << t.body;
  // From then on every route of the dataset says so, the raw CSV included.
  for (const std::string& route : {path + "/trajectories", path + "/trajectories/1",
                                   path + "/trajectories/0.csv", path + "/baselines"}) {
    Reply r = server.get(route);
    EXPECT_EQ(r.status, 409) << route << ": " << r.body;
    EXPECT_NE(r.parsed()["error"]["message"].get<std::string>().find("is damaged"),
              std::string::npos)
        << r.body;
  }
  const json shown = server.get(path).parsed();
  EXPECT_NE(shown["damaged"].get<std::string>().find("is damaged"), std::string::npos) << shown;
  Reply s = server.post("/api/v1/sweeps", sweep_body(id, 1));
  EXPECT_EQ(s.status, 409) << s.body;
  EXPECT_EQ(s.parsed()["error"]["field"], "dataset_id") << s.body;
  EXPECT_EQ(server.get("/api/v1/sweeps").parsed()["total"], 0);
  EXPECT_TRUE(log_has(server, {"dataset " + std::to_string(id) + " is damaged"}, 1));
  EXPECT_EQ(read_bytes(csv).size(), bytes.find(',', bytes.size() / 2) + 1);  // left as found

  // After a restart, the damage is found again when the files are first read: by a new sweep.
  ASSERT_EQ(server.terminate(), 0);
  ASSERT_TRUE(server.start()) << server.log();
  Reply again = server.post("/api/v1/sweeps", sweep_body(id, 1));
  EXPECT_EQ(again.status, 409) << again.body;
  EXPECT_EQ(again.parsed()["error"]["field"], "dataset_id") << again.body;
  EXPECT_EQ(server.get("/api/v1/health").status, 200);
}

TEST(Faults, CorruptResumeStateStartsTheJobOverFromEpochZero) {
  ScratchDir dir("faults-resume");
  const fs::path data = dir.path() / "data";
  ServerProcess server(data, {"--jobs", "1"});
  ASSERT_TRUE(server.start()) << server.log();
  Reply d = server.post("/api/v1/datasets", tiny_dataset(60));
  ASSERT_EQ(d.status, 201);
  const int64_t dataset = d.parsed()["id"].get<int64_t>();
  const int epochs = 6;
  Reply s = server.post("/api/v1/sweeps", sweep_body(dataset, epochs));
  ASSERT_EQ(s.status, 201);
  const std::string job = first_job(s);
  const std::string id = job.substr(job.rfind('/') + 1);
  ASSERT_TRUE(server.wait_for(
      job, [](const json& j) { return j["state"] == "running" && j["epoch"] >= 2; }));
  server.kill9();
  const fs::path state = data / "jobs" / id / "state" / "resume-state.safetensors";
  const std::string bytes = read_bytes(state);
  ASSERT_FALSE(bytes.empty());
  write_bytes(state, bytes.substr(0, bytes.size() / 2));

  ASSERT_TRUE(server.start()) << server.log();
  ASSERT_TRUE(server.wait_for(job, [](const json& j) { return is_final_state(j["state"]); }))
      << server.get(job).body;
  EXPECT_TRUE(log_has(server, {"job " + id + " cannot resume", "starts over from epoch 0"}, 1))
      << server.log();
  EXPECT_TRUE(fs::exists(state.string() + ".unusable"));
  const json again = server.get(job).parsed();
  EXPECT_EQ(again["state"], "succeeded") << again;
  EXPECT_EQ(again["attempts"], 2);
  // A fresh run of the same job: started over, it ends with the very same numbers.
  Reply f = server.post("/api/v1/sweeps", sweep_body(dataset, epochs));
  ASSERT_EQ(f.status, 201);
  const std::string fresh = first_job(f);
  ASSERT_TRUE(server.wait_for(fresh, [](const json& j) { return j["state"] == "succeeded"; }));
  const json m1 = server.get(job + "/metrics").parsed();
  ASSERT_EQ(m1["epochs"].size(), static_cast<size_t>(epochs));
  EXPECT_EQ(numbers(m1), numbers(server.get(fresh + "/metrics").parsed()));
  EXPECT_EQ(server.get(job + "/checkpoint").header("ETag"),
            server.get(fresh + "/checkpoint").header("ETag"));
}

}  // namespace
}  // namespace phri::testing
