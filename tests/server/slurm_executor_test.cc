// The Slurm executor and the worker protocol with the real binary on both ends: `phri serve
// --executor slurm` hands jobs to a stand-in for sbatch/squeue/scancel (tests/server/fake_slurm:
// background processes instead of cluster jobs) whose jobs run the real `phri worker`, which
// trains and reports over HTTP. The real Slurm daemons are exercised by scripts/test-slurm.sh.
#include <gtest/gtest.h>
#include <signal.h>

#include <fstream>
#include <regex>

#include "raw_http.h"
#include "server_harness.h"

namespace phri::testing {
namespace {

const std::string kFakeSlurm = PHRI_SOURCE_DIR "/tests/server/fake_slurm";

json sweep_body(int64_t dataset, const json& conditions, const json& seeds, const json& config) {
  return {{"dataset_id", dataset},
          {"preset", "smoke"},
          {"conditions", conditions},
          {"seeds", seeds},
          {"config", config}};
}

std::string job_path(int64_t id) {
  return "/api/v1/jobs/" + std::to_string(id);
}

// A Slurm-executor server on its own data folder with its own fake scheduler state; its
// workers make their work folders under its own temporary folder (TMPDIR).
class SlurmServer {
 public:
  // extra: more arguments of phri serve.
  explicit SlurmServer(const std::string& stem, const std::vector<std::string>& extra = {})
      : dir_(stem),
        slurm_dir_(dir_.path() / "slurm"),
        worker_tmp_(dir_.path() / "tmp"),
        server_(dir_.path() / "data", slurm_args(extra),
                {"FAKE_SLURM_DIR=" + slurm_dir_.string(), "TMPDIR=" + worker_tmp_.string()}) {
    fs::create_directories(slurm_dir_);
    fs::create_directories(worker_tmp_);
  }
  // The jobs end as scancel ends them (SIGTERM to the job and its worker), and their workers
  // have a moment to remove their work folders.
  ~SlurmServer() {
    server_.kill9();
    std::string ids;
    for (pid_t pid : jobs()) ids += " " + std::to_string(pid);
    if (!ids.empty()) std::system((kFakeSlurm + "/scancel" + ids).c_str());
    leftover_work_folders(10);
    for (pid_t pid : jobs()) ::kill(pid, SIGKILL);
  }
  ServerProcess& server() { return server_; }
  const fs::path& data() const { return data_; }
  static std::vector<std::string> slurm_args(std::vector<std::string> extra) {
    const std::vector<std::string> args = {"--executor", "slurm",        "--slurm-bin",
                                           kFakeSlurm,   "--slurm-poll", "1"};
    extra.insert(extra.begin(), args.begin(), args.end());
    return extra;
  }
  // The work folders workers left, waiting up to seconds for them to go: "" once none is left.
  std::string leftover_work_folders(double seconds) const {
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::milliseconds(static_cast<int>(seconds * 1000 * slowdown()));
    while (!fs::is_empty(worker_tmp_) && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    std::string names;
    for (const fs::directory_entry& e : fs::directory_iterator(worker_tmp_)) {
      names += (names.empty() ? "" : " ") + e.path().filename().string();
    }
    return names;
  }
  void flag(const std::string& name, bool on) {
    if (on)
      std::ofstream(slurm_dir_ / name) << "1";
    else
      fs::remove(slurm_dir_ / name);
  }
  // The fake scheduler's job ids (the processes' ids), oldest first.
  std::vector<pid_t> jobs() const {
    std::vector<pid_t> out;
    std::ifstream in(slurm_dir_ / "jobs");
    for (pid_t pid; in >> pid;) out.push_back(pid);
    return out;
  }
  // The lease token written into a job's batch script.
  std::string token(int64_t job) const {
    std::ifstream in(dir_.path() / "data" / "jobs" / std::to_string(job) / "worker.sbatch");
    std::stringstream ss;
    ss << in.rdbuf();
    std::smatch m;
    const std::string text = ss.str();
    return std::regex_search(text, m, std::regex("PHRI_WORKER_TOKEN='([0-9a-f]+)'")) ? m[1].str()
                                                                                     : "";
  }

 private:
  ScratchDir dir_;
  fs::path slurm_dir_;
  fs::path worker_tmp_;
  fs::path data_ = dir_.path() / "data";
  ServerProcess server_;
};

int64_t make_dataset(ServerProcess& s, int steps = 60) {
  Reply d = s.post("/api/v1/datasets", tiny_dataset(steps));
  EXPECT_EQ(d.status, 201) << d.body;
  return d.parsed()["id"].get<int64_t>();
}

std::vector<int64_t> make_sweep(ServerProcess& s, const json& body) {
  Reply r = s.post("/api/v1/sweeps", body);
  EXPECT_EQ(r.status, 201) << r.body;
  return r.parsed()["jobs"].get<std::vector<int64_t>>();
}

void expect_all_succeed(ServerProcess& s, const std::vector<int64_t>& jobs, double timeout_s) {
  for (int64_t id : jobs) {
    ASSERT_TRUE(s.wait_for(
        job_path(id), [](const json& j) { return is_final_state(j["state"]); }, timeout_s))
        << s.get(job_path(id)).body << "\n"
        << s.log();
    EXPECT_EQ(s.get(job_path(id)).parsed()["state"], "succeeded")
        << s.get(job_path(id)).body << "\n"
        << s.log();
  }
}

TEST(SlurmExecutor, WorkersGiveTheLocalExecutorsNumbers) {
  SlurmServer slurm("slurm-same");
  ASSERT_TRUE(slurm.server().start()) << slurm.server().log();
  ScratchDir local_dir("slurm-same-local");
  ServerProcess local(local_dir.path() / "data", {"--jobs", "2"});
  ASSERT_TRUE(local.start()) << local.log();
  const json body =
      sweep_body(make_dataset(slurm.server()), {"+D+A+C", "-D-A-C"}, {0, 1}, {{"epochs", 2}});
  ASSERT_EQ(make_dataset(local), 1);
  const std::vector<int64_t> jobs = make_sweep(slurm.server(), body);
  ASSERT_EQ(make_sweep(local, body), jobs);
  expect_all_succeed(slurm.server(), jobs, 120);
  expect_all_succeed(local, jobs, 120);
  EXPECT_EQ(slurm.jobs().size(), jobs.size());
  for (int64_t id : jobs) {
    const std::string p = job_path(id);
    EXPECT_EQ(numbers(slurm.server().get(p + "/metrics").parsed()),
              numbers(local.get(p + "/metrics").parsed()))
        << id;
    EXPECT_EQ(slurm.server().get(p + "/latent?split=all").body,
              local.get(p + "/latent?split=all").body)
        << id;
    EXPECT_EQ(slurm.server().get(p + "/checkpoint").body, local.get(p + "/checkpoint").body) << id;
    EXPECT_EQ(slurm.server().get(p).parsed()["attempts"], 1);
    // Each side records what trained the job: the worker reports its own from its machine.
    const json worker = slurm.server().get(p).parsed()["provenance"];
    const json server = local.get(p).parsed()["provenance"];
    ASSERT_TRUE(worker.is_object() && server.is_object()) << worker << " " << server;
    EXPECT_EQ(worker["executor"], "slurm");
    EXPECT_EQ(server["executor"], "local");
    for (const json& prov : {worker, server}) {
      EXPECT_EQ(prov["commit"], PHRI_COMMIT);
      EXPECT_EQ(prov["threads"], 1);
      EXPECT_FALSE(prov["host"].get<std::string>().empty());
      EXPECT_GT(prov["cpu_seconds"].get<double>(), 0);
      EXPECT_GT(prov["peak_rss_mb"].get<double>(), 0);
      EXPECT_GT(prov["train_wall_seconds"].get<double>(), 0);
    }
  }
  EXPECT_EQ(slurm.server().get("/api/v1/sweeps/1/separability").body,
            local.get("/api/v1/sweeps/1/separability").body);
  EXPECT_EQ(slurm.server().get("/api/v1/health").parsed()["executor"]["kind"], "slurm");
}

TEST(SlurmExecutor, LostSlurmJobResumesFromItsLastEpoch) {
  SlurmServer slurm("slurm-lost");
  ASSERT_TRUE(slurm.server().start()) << slurm.server().log();
  ServerProcess& s = slurm.server();
  const json body = sweep_body(make_dataset(s, 200), {"+D+A+C"}, {3}, {{"epochs", 60}});
  const int64_t job = make_sweep(s, body)[0];
  ASSERT_TRUE(s.wait_for(job_path(job), [](const json& j) { return j["epoch"] >= 2; })) << s.log();
  ASSERT_EQ(s.get(job_path(job)).parsed()["state"], "running");
  // The scheduler loses the job (as a node failure or a time limit would).
  ::kill(slurm.jobs().back(), SIGKILL);
  const int64_t again = make_sweep(s, body)[0];  // the same job, undisturbed
  expect_all_succeed(s, {job, again}, 300);
  // "… ended (STATE) without a result[; its log … ends: LINE]; back to the queue (1 of 3 …)":
  // the log's last line is there only when the worker wrote one before it was killed.
  const std::string log = s.log();
  const size_t lost = log.find("without a result");
  ASSERT_NE(lost, std::string::npos) << log;
  EXPECT_NE(log.find("; back to the queue (1 of", lost), std::string::npos) << log;
  EXPECT_EQ(s.get(job_path(job)).parsed()["attempts"], 2);
  EXPECT_EQ(numbers(s.get(job_path(job) + "/metrics").parsed()),
            numbers(s.get(job_path(again) + "/metrics").parsed()));
  EXPECT_EQ(s.get(job_path(job) + "/checkpoint").body, s.get(job_path(again) + "/checkpoint").body);
  // The lost job's worker, refused by the server once the job was queued again, ended too.
  EXPECT_EQ(slurm.leftover_work_folders(60), "") << s.log();
}

TEST(SlurmExecutor, CancelEndsTheSlurmJobAndRetryRunsItAgain) {
  SlurmServer slurm("slurm-cancel");
  ASSERT_TRUE(slurm.server().start()) << slurm.server().log();
  ServerProcess& s = slurm.server();
  const int64_t job =
      make_sweep(s, sweep_body(make_dataset(s, 200), {"-D+A+C"}, {0}, {{"epochs", 200}}))[0];
  ASSERT_TRUE(s.wait_for(job_path(job), [](const json& j) { return j["epoch"] >= 1; })) << s.log();
  const pid_t worker = slurm.jobs().back();
  Reply c = s.post(job_path(job) + "/cancel", json::object());
  ASSERT_EQ(c.status, 200) << c.body;
  EXPECT_EQ(c.parsed()["state"], "cancelled");
  // scancel ended the worker.
  bool gone = false;
  for (int i = 0; i < 200 && !gone; ++i) {
    gone = ::kill(worker, 0) != 0 ||
           std::ifstream("/proc/" + std::to_string(worker) + "/stat").good() == false;
    if (!gone) {
      std::ifstream stat("/proc/" + std::to_string(worker) + "/stat");
      std::string pid, comm, state;
      stat >> pid >> comm >> state;
      gone = state == "Z";
    }
    if (!gone) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_TRUE(gone);
  // The worker took scancel's SIGTERM, stopped at a step and removed its work folder.
  EXPECT_EQ(slurm.leftover_work_folders(20), "") << s.log();
  EXPECT_EQ(s.post(job_path(job) + "/cancel", json::object()).status, 409);
  Reply r = s.post(job_path(job) + "/retry", json::object());
  ASSERT_EQ(r.status, 200) << r.body;
  ASSERT_TRUE(s.wait_for(job_path(job), [](const json& j) { return j["state"] == "running"; }))
      << s.log();
  EXPECT_EQ(slurm.jobs().size(), 2u);
}

TEST(SlurmExecutor, SubmissionRefusedKeepsTheJobQueued) {
  SlurmServer slurm("slurm-refused");
  slurm.flag("refuse", true);
  ASSERT_TRUE(slurm.server().start()) << slurm.server().log();
  ServerProcess& s = slurm.server();
  const int64_t job =
      make_sweep(s, sweep_body(make_dataset(s), {"+D+A+C"}, {0}, {{"epochs", 1}}))[0];
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  EXPECT_EQ(s.get(job_path(job)).parsed()["state"], "queued");
  EXPECT_NE(s.log().find("controller unreachable (fake)"), std::string::npos) << s.log();
  slurm.flag("refuse", false);
  expect_all_succeed(s, {job}, 120);
}

// A worker that cannot reach its server waits between retries; SIGTERM ends the wait at once,
// and the worker still removes its work folder.
TEST(Worker, SigtermEndsItsRetriesAndRemovesItsFolder) {
  ScratchDir dir("worker-sigterm");
  const std::string work = (dir.path() / "w").string();
  std::vector<std::string> args = {phri_binary(), "worker", "--server",        "http://127.0.0.1:1",
                                   "--job",       "1",      "--token",         "t",
                                   "--work-dir",  work,     "--retry-seconds", "600"};
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int null = ::open("/dev/null", O_WRONLY);
    ::dup2(null, 2);
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  ASSERT_GT(pid, 0);
  for (int i = 0; i < 100 && !fs::exists(work); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_TRUE(fs::exists(work));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // into its first retry's wait
  const auto sent = std::chrono::steady_clock::now();
  ::kill(pid, SIGTERM);
  // It ends within seconds, not after the 600 s of retries.
  const auto deadline = sent + std::chrono::milliseconds(static_cast<int>(5000 * slowdown()));
  int status = 0;
  bool ended = false;
  while (!(ended = ::waitpid(pid, &status, WNOHANG) == pid) &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (!ended) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, &status, 0);
  }
  ASSERT_TRUE(ended) << "the worker went on retrying after SIGTERM";
  ASSERT_TRUE(WIFEXITED(status)) << "ended by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 1);
  EXPECT_FALSE(fs::exists(work));
}

TEST(WorkerRoutes, NeedTheLeaseAndTakeRepeatedReportsOnce) {
  SlurmServer slurm("slurm-routes", {"--max-upload-mb", "1"});
  slurm.flag("hold", true);  // the Slurm job never runs: this test is the worker
  ASSERT_TRUE(slurm.server().start()) << slurm.server().log();
  ServerProcess& s = slurm.server();
  const int64_t job =
      make_sweep(s, sweep_body(make_dataset(s), {"+D+A+C"}, {0}, {{"epochs", 2}}))[0];
  ASSERT_TRUE(s.wait_for(job_path(job), [&](const json&) { return !slurm.token(job).empty(); }));
  const std::string token = slurm.token(job);
  const std::string base = "/api/v1/worker/jobs/" + std::to_string(job);
  const httplib::Headers lease = {{"Authorization", "Bearer " + token}};

  for (const httplib::Headers& wrong :
       {httplib::Headers{}, httplib::Headers{{"Authorization", "Bearer " + token + "0"}}}) {
    EXPECT_EQ(s.request("POST", base + "/start", "{}", "application/json", wrong).status, 401);
    EXPECT_EQ(s.get(base + "/dataset", wrong).status, 401);
  }
  // Another job's path with this job's token.
  EXPECT_EQ(
      s.request("POST", "/api/v1/worker/jobs/999/start", "{}", "application/json", lease).status,
      401);
  // Nothing is accepted before the worker starts the job.
  const json epoch = {{"record",
                       {{"epoch", 1},
                        {"loss", 0.5},
                        {"val", {{"obs_mse", 1}, {"action_mse", 2}, {"policy_mse", 3}}},
                        {"seconds", 0.1}}},
                      {"progress", 0.5}};
  EXPECT_EQ(s.request("POST", base + "/epochs", epoch.dump(), "application/json", lease).status,
            409);
  Reply start = s.request("POST", base + "/start", "{}", "application/json", lease);
  ASSERT_EQ(start.status, 200) << start.body;
  EXPECT_EQ(start.parsed()["state"], "running");
  EXPECT_EQ(start.parsed()["config"]["epochs"], 2);
  EXPECT_EQ(s.request("POST", base + "/start", "{}", "application/json", lease).status, 200);
  EXPECT_EQ(s.get(job_path(job)).parsed()["attempts"], 1);  // a repeated start is one attempt
  Reply tar = s.get(base + "/dataset", lease);
  ASSERT_EQ(tar.status, 200);
  EXPECT_EQ(tar.header("Content-Type"), "application/x-tar");
  EXPECT_NE(tar.body.find("manifest.json"), std::string::npos);
  // Packed once into the data folder's tmp and sent from there to every worker of the dataset.
  EXPECT_EQ(fs::file_size(slurm.data() / "tmp" / "dataset-1.tar"), tar.body.size());
  EXPECT_EQ(s.get(base + "/dataset", lease).body, tar.body);
  EXPECT_EQ(s.get(base + "/state", lease).status, 404);

  // The same epoch twice is one record.
  for (int i = 0; i < 2; ++i) {
    Reply e = s.request("POST", base + "/epochs", epoch.dump(), "application/json", lease);
    ASSERT_EQ(e.status, 200) << e.body;
    EXPECT_EQ(e.parsed()["cancel"], false);
  }
  EXPECT_EQ(s.get(job_path(job) + "/metrics").parsed()["epochs"].size(), 1u);
  // Bad reports are refused by field and change nothing.
  json bad = epoch;
  bad["progress"] = 2;
  Reply b = s.request("POST", base + "/epochs", bad.dump(), "application/json", lease);
  EXPECT_EQ(b.status, 400);
  EXPECT_EQ(b.parsed()["error"]["field"], "progress");
  Reply p = s.request("POST", base + "/progress", R"({"progress":0.5,"extra":1})",
                      "application/json", lease);
  EXPECT_EQ(p.status, 400);
  EXPECT_EQ(p.parsed()["error"]["field"], "extra");
  Reply f = s.request("POST", base + "/fail", R"({"error":"x","provenance":[]})",
                      "application/json", lease);
  EXPECT_EQ(f.status, 400);
  EXPECT_EQ(f.parsed()["error"]["field"], "provenance");
  for (const char* what : {"/state", "/checkpoint"}) {
    Reply g =
        s.request("PUT", base + what, "not a safetensors file", "application/octet-stream", lease);
    EXPECT_EQ(g.status, 400) << what << " " << g.body;
  }
  EXPECT_EQ(s.get(base + "/state", lease).status, 404);
  // Uploads stream to a file: one beyond --max-upload-mb is cut off with 413, and one with the
  // wrong token is read and refused; nothing is kept, and the server goes on.
  std::string chunked = "PUT " + base + "/state HTTP/1.1\r\nHost: 127.0.0.1\r\n" +
                        "Authorization: Bearer " + token +
                        "\r\nContent-Type: application/octet-stream\r\n" +
                        "Transfer-Encoding: chunked\r\nConnection: close\r\n\r\n";
  for (int i = 0; i < 40; ++i) chunked += "10000\r\n" + std::string(0x10000, 'x') + "\r\n";
  RawReply big = raw_request(s.port(), chunked + "0\r\n\r\n");
  EXPECT_EQ(big.status, 413) << big.head;
  const httplib::Headers wrong = {{"Authorization", "Bearer " + token + "0"}};
  EXPECT_EQ(s.request("PUT", base + "/checkpoint", std::string(1000, 'x'),
                      "application/octet-stream", wrong)
                .status,
            401);
  EXPECT_EQ(s.get(base + "/state", lease).status, 404);
  Reply early = s.request("POST", base + "/finish", R"({"test":{"obs_mse":1,"action_mse":1,
      "policy_mse":1},"latents":[]})",
                          "application/json", lease);
  EXPECT_EQ(early.status, 409);
  EXPECT_EQ(early.parsed()["error"]["field"], "checkpoint");

  // The real worker with that lease trains the job to the end (from epoch 1: no state was sent),
  // on two threads, and reports its provenance with the result.
  ScratchDir work("slurm-routes-work");
  const std::string command =
      phri_binary() + " worker --server http://127.0.0.1:" + std::to_string(s.port()) + " --job " +
      std::to_string(job) + " --token " + token + " --threads 2 --work-dir " +
      (work.path() / "w").string() + " > " + (work.path() / "log").string() + " 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0);
  const json done = s.get(job_path(job)).parsed();
  EXPECT_EQ(done["state"], "succeeded");
  EXPECT_EQ(s.get(job_path(job) + "/metrics").parsed()["epochs"].size(), 2u);
  EXPECT_EQ(done["provenance"]["executor"], "slurm") << done.dump();
  EXPECT_EQ(done["provenance"]["threads"], 2);
  EXPECT_GT(done["provenance"]["cpu_seconds"].get<double>(), 0);
  EXPECT_FALSE(fs::exists(work.path() / "w"));  // the scratch folder is gone
  // A repeated finish answers as the first; a late failure report is refused.
  Reply again = s.request("POST", base + "/finish", "{}", "application/json", lease);
  EXPECT_EQ(again.status, 200);
  EXPECT_EQ(again.parsed()["state"], "succeeded");
  EXPECT_EQ(
      s.request("POST", base + "/fail", R"({"error":"late"})", "application/json", lease).status,
      409);
  EXPECT_EQ(s.get(job_path(job)).parsed()["state"], "succeeded");
  // A worker without a token is told so.
  const std::string no_token = std::string("env -u PHRI_WORKER_TOKEN ") + phri_binary() +
                               " worker --server http://127.0.0.1:1 --job 1 > /dev/null 2>&1";
  EXPECT_EQ(WEXITSTATUS(std::system(no_token.c_str())), 2);
}

}  // namespace
}  // namespace phri::testing
