// A job's provenance (docs/api.md#job-provenance): its JSON both ways and what the meter counts,
// then over a real server: a finished job's binary, host and cost in the job resource, the list
// and jobs.csv, none for a cancelled job, and none for a job finished before the table existed
// (a database of the previous schema, upgraded in place).
#include "jobs/provenance.h"

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <time.h>
#include <unistd.h>

#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "server_harness.h"

namespace phri::testing {
namespace {

using server::CpuClock;
using server::JobProvenance;
using server::provenance_from_json;
using server::TrainingMeter;

// The names of jobs.csv's provenance columns, its last ones.
const std::vector<std::string> kColumns = {
    "provenance_version", "provenance_commit", "executor",          "host", "threads",
    "cpu_seconds",        "peak_rss_mb",       "train_wall_seconds"};

std::string host_name() {
  char name[256] = {0};
  ::gethostname(name, sizeof name - 1);
  return name;
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

// The last n cells of a CSV line whose cells hold no comma.
std::vector<std::string> last_cells(const std::string& line, size_t n) {
  std::vector<std::string> cells;
  std::stringstream in(line);
  for (std::string c; std::getline(in, c, ',');) cells.push_back(c);
  if (!line.empty() && line.back() == ',') cells.push_back("");
  if (cells.size() < n) return cells;
  return std::vector<std::string>(cells.end() - static_cast<std::ptrdiff_t>(n), cells.end());
}

double thread_cpu_seconds() {
  timespec t{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_nsec) * 1e-9;
}

TEST(Provenance, JsonReadsBackAndRefusesByField) {
  JobProvenance p = server::this_binary("slurm");
  EXPECT_EQ(p.version, PHRI_VERSION);
  EXPECT_EQ(p.commit, PHRI_COMMIT);
  EXPECT_EQ(p.host, host_name());
  p.threads = 4;
  p.cpu_seconds = 12.25;
  p.peak_rss_mb = 300.5;
  p.train_wall_seconds = 3.5;
  const json j = server::to_json(p);
  Result<JobProvenance> back = provenance_from_json(j, "provenance");
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(server::to_json(*back), j);

  const auto refused = [&](json bad, const std::string& field) {
    Result<JobProvenance> r = provenance_from_json(bad, "provenance");
    ASSERT_FALSE(r.ok()) << bad.dump();
    EXPECT_EQ(r.status().code(), Status::Code::kInvalidArgument);
    EXPECT_EQ(r.status().field(), field) << r.status().message();
  };
  refused(json::array(), "provenance");
  for (const char* key : {"version", "commit", "executor", "host", "threads", "cpu_seconds",
                          "peak_rss_mb", "train_wall_seconds"}) {
    json missing = j;
    missing.erase(key);
    refused(missing, std::string("provenance.") + key);
  }
  const std::vector<std::pair<json, std::string>> bad_values = {
      {{{"threads", 0}}, "provenance.threads"},
      {{{"threads", 1.5}}, "provenance.threads"},
      {{{"cpu_seconds", -1}}, "provenance.cpu_seconds"},
      {{{"peak_rss_mb", "a lot"}}, "provenance.peak_rss_mb"},
      {{{"executor", "cloud"}}, "provenance.executor"},
      {{{"host", ""}}, "provenance.host"},
      {{{"extra", 1}}, "provenance.extra"}};
  for (const auto& [change, field] : bad_values) {
    json bad = j;
    bad.update(change);
    refused(bad, field);
  }
}

// The thread clock counts the calling thread alone; the process clock every thread.
TEST(Provenance, MeterCountsItsClocksThreads) {
  const TrainingMeter thread(CpuClock::kThread);
  const TrainingMeter process(CpuClock::kProcess);
  std::thread([] {
    const double start = thread_cpu_seconds();
    while (thread_cpu_seconds() - start < 0.2) {
    }
  }).join();
  const JobProvenance t = thread.stop("local", 1);
  const JobProvenance p = process.stop("slurm", 2);
  EXPECT_LT(t.cpu_seconds, 0.1);
  EXPECT_GE(p.cpu_seconds, 0.2);
  EXPECT_GE(t.train_wall_seconds, 0.2);
  EXPECT_GT(p.peak_rss_mb, 0);
  EXPECT_EQ(t.executor, "local");
  EXPECT_EQ(p.threads, 2);
}

class ProvenanceApi : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = std::make_unique<ServerProcess>(dir_.path() / "data",
                                              std::vector<std::string>{"--jobs", "1"});
    ASSERT_TRUE(server_->start()) << server_->log();
    Reply d = server_->post("/api/v1/datasets", tiny_dataset(60));
    ASSERT_EQ(d.status, 201) << d.body;
    dataset_ = d.parsed()["id"].get<int64_t>();
  }
  // A one-job smoke sweep; its job's path.
  std::string submit(int epochs) {
    Reply r = server_->post("/api/v1/sweeps", {{"dataset_id", dataset_},
                                               {"preset", "smoke"},
                                               {"conditions", {"+D+A+C"}},
                                               {"seeds", {0}},
                                               {"config", {{"epochs", epochs}}}});
    EXPECT_EQ(r.status, 201) << r.body;
    return "/api/v1/jobs/" + std::to_string(r.parsed()["jobs"][0].get<int64_t>());
  }
  // The job at path once it has succeeded.
  json succeeded(const std::string& path) {
    EXPECT_TRUE(server_->wait_for(
        path, [](const json& j) { return is_final_state(j["state"]); }, 120))
        << server_->log();
    const json job = server_->get(path).parsed();
    EXPECT_EQ(job["state"], "succeeded") << job.dump();
    return job;
  }

  ScratchDir dir_{"provenance"};
  std::unique_ptr<ServerProcess> server_;
  int64_t dataset_ = 0;
};

TEST_F(ProvenanceApi, AFinishedJobSaysWhatTrainedItAndWhatItCost) {
  const json job = succeeded(submit(2));
  const json p = job["provenance"];
  ASSERT_TRUE(p.is_object()) << job.dump();
  EXPECT_EQ(p["version"], PHRI_VERSION);
  EXPECT_EQ(p["commit"], PHRI_COMMIT);
  EXPECT_EQ(p["executor"], "local");
  EXPECT_EQ(p["host"], host_name());
  EXPECT_FALSE(p["host"].get<std::string>().empty());
  EXPECT_EQ(p["threads"], 1);
  EXPECT_GT(p["cpu_seconds"].get<double>(), 0);
  EXPECT_GT(p["peak_rss_mb"].get<double>(), 0);
  EXPECT_GT(p["train_wall_seconds"].get<double>(), 0);
  // One thread uses no more CPU time than the wall time it ran (a clock tick aside).
  EXPECT_LE(p["cpu_seconds"].get<double>(), p["train_wall_seconds"].get<double>() + 0.01);

  // The list serves the same.
  const json list = server_->get("/api/v1/jobs?sweep_id=1").parsed();
  ASSERT_EQ(list["items"].size(), 1u) << list.dump();
  EXPECT_EQ(list["items"][0]["provenance"], p);

  // jobs.csv ends with a column per field, each number as the JSON's double.
  Reply csv = server_->get("/api/v1/sweeps/1/jobs.csv");
  ASSERT_EQ(csv.status, 200) << csv.body;
  const std::vector<std::string> rows = lines(csv.body);
  ASSERT_EQ(rows.size(), 2u) << csv.body;
  EXPECT_EQ(last_cells(rows[0], kColumns.size()), kColumns) << rows[0];
  const std::vector<std::string> cells = last_cells(rows[1], kColumns.size());
  ASSERT_EQ(cells.size(), kColumns.size()) << rows[1];
  EXPECT_EQ(cells[0], PHRI_VERSION);
  EXPECT_EQ(cells[1], PHRI_COMMIT);
  EXPECT_EQ(cells[2], "local");
  EXPECT_EQ(cells[3], host_name());
  EXPECT_EQ(cells[4], "1");
  EXPECT_EQ(std::stod(cells[5]), p["cpu_seconds"].get<double>());
  EXPECT_EQ(std::stod(cells[6]), p["peak_rss_mb"].get<double>());
  EXPECT_EQ(std::stod(cells[7]), p["train_wall_seconds"].get<double>());

  // The OpenAPI schema describes every field served.
  const json schemas = server_->get("/api/v1/openapi.json").parsed()["components"]["schemas"];
  ASSERT_TRUE(schemas["Job"]["properties"].contains("provenance"));
  std::set<std::string> required, served;
  for (const json& k : schemas["Provenance"]["required"]) required.insert(k.get<std::string>());
  for (const auto& [k, v] : p.items()) served.insert(k);
  EXPECT_EQ(required, served);
  for (const std::string& k : served) {
    EXPECT_TRUE(schemas["Provenance"]["properties"].contains(k)) << k;
  }
}

TEST_F(ProvenanceApi, ACancelledJobHasNone) {
  const std::string path = submit(100000);
  ASSERT_TRUE(server_->wait_for(path, [](const json& j) {
    return j["state"] == "running" && j["progress"] > 0;
  })) << server_->log();
  EXPECT_TRUE(server_->get(path).parsed()["provenance"].is_null());  // not while it runs
  ASSERT_EQ(server_->request("POST", path + "/cancel").status, 200);
  ASSERT_TRUE(server_->wait_for(path, [](const json& j) { return j["state"] == "cancelled"; }));
  EXPECT_TRUE(server_->get(path).parsed()["provenance"].is_null());
  const std::vector<std::string> rows = lines(server_->get("/api/v1/sweeps/1/jobs.csv").body);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(last_cells(rows[1], kColumns.size()), std::vector<std::string>(kColumns.size(), ""))
      << rows[1];
}

// A data folder whose job finished before migration 0010 (its database taken back to the
// previous schema while the server is stopped): served again, the table is added in place, the
// job reads as it did with provenance null, and the next job records one.
TEST_F(ProvenanceApi, AJobFinishedBeforeTheTableExistedHasNone) {
  const std::string before = submit(1);
  ASSERT_TRUE(succeeded(before)["provenance"].is_object());
  ASSERT_EQ(server_->terminate(), 0) << server_->log();

  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((dir_.path() / "data" / "phri.db").c_str(), &db), SQLITE_OK);
  char* error = nullptr;
  const int rc = sqlite3_exec(db,
                              "DROP TABLE job_provenance; "
                              "DELETE FROM schema_migrations WHERE version = 10;",
                              nullptr, nullptr, &error);
  const std::string message = error ? error : "";
  sqlite3_free(error);
  sqlite3_close(db);
  ASSERT_EQ(rc, SQLITE_OK) << message;

  ASSERT_TRUE(server_->start()) << server_->log();
  EXPECT_GE(server_->get("/api/v1/health").parsed()["schema_version"].get<int>(), 10);
  const json job = server_->get(before).parsed();
  EXPECT_EQ(job["state"], "succeeded");
  EXPECT_TRUE(job["test"].is_object());
  EXPECT_TRUE(job.contains("provenance"));
  EXPECT_TRUE(job["provenance"].is_null()) << job.dump();
  EXPECT_TRUE(server_->get("/api/v1/jobs").parsed()["items"][0]["provenance"].is_null());
  const std::vector<std::string> rows = lines(server_->get("/api/v1/sweeps/1/jobs.csv").body);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(last_cells(rows[1], kColumns.size()), std::vector<std::string>(kColumns.size(), ""))
      << rows[1];

  const json after = succeeded(submit(1));
  ASSERT_TRUE(after["provenance"].is_object()) << after.dump();
  EXPECT_EQ(after["provenance"]["commit"], PHRI_COMMIT);
}

}  // namespace
}  // namespace phri::testing
