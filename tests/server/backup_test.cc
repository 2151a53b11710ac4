// phri backup against a server that is training: the online copy of phri.db, restored into a
// fresh data folder with the datasets/ and jobs/ folders copied beside it, serves the jobs that
// had finished with the very same answers, and the jobs still running at the copy finish there
// with the same numbers as in the original folder.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <array>
#include <cstdio>
#include <iostream>

#include "server_harness.h"

namespace phri::testing {
namespace {

// phri ARGS, its stdout and stderr together.
CommandResult run_phri(const std::string& args) {
  return run_shell(phri_binary() + " " + args);
}

// The ids of the jobs a database file holds as succeeded.
std::vector<int64_t> succeeded_jobs(const fs::path& db_path) {
  std::vector<int64_t> ids;
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db, "SELECT id FROM jobs WHERE state = 'succeeded' ORDER BY id", -1, &st,
                           nullptr) == SQLITE_OK) {
      while (sqlite3_step(st) == SQLITE_ROW) ids.push_back(sqlite3_column_int64(st, 0));
    }
    sqlite3_finalize(st);
  }
  sqlite3_close(db);
  return ids;
}

// What a reader sees of one finished job: its record, metrics, latents and checkpoint.
struct JobAnswers {
  std::string job, metrics, latent, checkpoint, etag;
};

JobAnswers answers(const ServerProcess& server, int64_t id) {
  const std::string path = "/api/v1/jobs/" + std::to_string(id);
  Reply checkpoint = server.get(path + "/checkpoint");
  return {server.get(path).body, server.get(path + "/metrics").body,
          server.get(path + "/latent").body, checkpoint.body, checkpoint.header("ETag")};
}

TEST(Backup, OnlineCopyWhileTrainingRestoresTheFinishedResults) {
  ScratchDir dir("backup");
  const fs::path data = dir.path() / "data";
  ServerProcess server(data, {"--jobs", "1"});
  ASSERT_TRUE(server.start()) << server.log();
  Reply d = server.post("/api/v1/datasets", tiny_dataset(60));
  ASSERT_EQ(d.status, 201) << d.body;
  const json body = {{"dataset_id", d.parsed()["id"]},
                     {"preset", "smoke"},
                     {"conditions", {"+D+A+C", "-D-A-C", "+D-A+C", "-D+A-C"}},
                     {"seeds", {0}},
                     {"config", {{"epochs", 12}}}};
  Reply s = server.post("/api/v1/sweeps", body);
  ASSERT_EQ(s.status, 201) << s.body;
  const std::vector<int64_t> jobs = s.parsed()["jobs"].get<std::vector<int64_t>>();
  const std::string sweep = "/api/v1/sweeps/" + std::to_string(s.parsed()["id"].get<int64_t>());
  // One job finished and the next one training: the copy is taken under the server's writes.
  ASSERT_TRUE(server.wait_for("/api/v1/jobs/" + std::to_string(jobs[1]), [](const json& j) {
    return j["epoch"] >= 2;
  })) << server.log();
  const fs::path copy = dir.path() / "phri-backup.db";
  CommandResult backup = run_phri("backup --data " + data.string() + " --out " + copy.string());
  ASSERT_EQ(backup.code, 0) << backup.out;
  EXPECT_NE(backup.out.find("backed up " + (data / "phri.db").string()), std::string::npos)
      << backup.out;
  const fs::path restored = dir.path() / "restored";
  fs::create_directories(restored);
  fs::copy(data / "datasets", restored / "datasets", fs::copy_options::recursive);
  fs::copy(data / "jobs", restored / "jobs", fs::copy_options::recursive);
  fs::copy_file(copy, restored / "phri.db");
  EXPECT_FALSE(fs::exists(copy.string() + ".partial"));
  const std::vector<int64_t> finished = succeeded_jobs(copy);
  ASSERT_GE(finished.size(), 1u);
  ASSERT_LT(finished.size(), jobs.size()) << "the sweep ended before the copy";

  ASSERT_TRUE(server.wait_for(sweep, [](const json& j) { return j["state"] == "succeeded"; }))
      << server.get(sweep).body;
  std::map<int64_t, JobAnswers> original;
  for (int64_t id : jobs) original[id] = answers(server, id);
  const std::string table = server.get(sweep + "/table").body;
  ASSERT_EQ(server.terminate(), 0) << server.log();

  ServerProcess again(restored, {"--jobs", "1"});
  const auto restart = std::chrono::steady_clock::now();
  ASSERT_TRUE(again.start()) << again.log();
  std::cout << backup.out << "the restored folder's server listened "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - restart).count()
            << " s after its start; " << finished.size() << " of " << jobs.size()
            << " jobs had finished at the copy" << std::endl;
  for (int64_t id : finished) {
    SCOPED_TRACE("job " + std::to_string(id) + ", finished at the copy");
    const JobAnswers a = answers(again, id);
    EXPECT_EQ(a.job, original[id].job);
    EXPECT_EQ(a.metrics, original[id].metrics);
    EXPECT_EQ(a.latent, original[id].latent);
    EXPECT_EQ(a.etag, original[id].etag);
    EXPECT_EQ(a.checkpoint, original[id].checkpoint);
  }
  // The jobs the copy holds as queued or running go on from there to the same numbers.
  ASSERT_TRUE(again.wait_for(sweep, [](const json& j) { return j["state"] == "succeeded"; }))
      << again.get(sweep).body << again.log();
  for (int64_t id : jobs) {
    SCOPED_TRACE("job " + std::to_string(id));
    const JobAnswers a = answers(again, id);
    EXPECT_EQ(numbers(json::parse(a.metrics)), numbers(json::parse(original[id].metrics)));
    EXPECT_EQ(a.etag, original[id].etag);
  }
  EXPECT_EQ(again.get(sweep + "/table").body, table);
}

TEST(Backup, RefusesAFolderWithoutADatabase) {
  ScratchDir dir("backup-none");
  CommandResult r = run_phri("backup --data " + (dir.path() / "nothing").string() + " --out " +
                             (dir.path() / "out.db").string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("no database to back up"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir.path() / "out.db"));
}

}  // namespace
}  // namespace phri::testing
