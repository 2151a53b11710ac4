// Housekeeping over the API: name, notes and tags of sweeps and jobs (PATCH), lists newest first
// and by tag, and deleting sweeps (refused while jobs run) and datasets (refused while a sweep
// uses them): rows and folders gone, a folder left by a crash between the commit and its removal
// gone at the next start.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "server_harness.h"

namespace phri::testing {
namespace {

class Housekeeping : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = std::make_unique<ServerProcess>(dir_.path() / "data",
                                              std::vector<std::string>{"--jobs", "1"});
    ASSERT_TRUE(server_->start()) << server_->log();
    Reply d = server_->post("/api/v1/datasets", tiny_dataset(40));
    ASSERT_EQ(d.status, 201) << d.body;
    dataset_ = d.parsed()["id"];
  }
  // A finished one-job smoke sweep.
  std::string sweep(int epochs = 1) {
    Reply s = server_->post("/api/v1/sweeps", {{"dataset_id", dataset_},
                                               {"preset", "smoke"},
                                               {"conditions", {"+D+A+C"}},
                                               {"seeds", {0}},
                                               {"config", {{"epochs", epochs}}}});
    EXPECT_EQ(s.status, 201) << s.body;
    return std::to_string(s.parsed()["id"].get<int64_t>());
  }
  void wait_done(const std::string& id) {
    ASSERT_TRUE(server_->wait_for("/api/v1/sweeps/" + id, [](const json& j) {
      return j["state"] == "succeeded" || j["state"] == "cancelled";
    }));
  }
  Reply patch(const std::string& path, const json& body) {
    return server_->request("PATCH", path, body.dump());
  }
  ScratchDir dir_{"housekeeping"};
  std::unique_ptr<ServerProcess> server_;
  json dataset_;
};

TEST_F(Housekeeping, NamesNotesAndTagsFilterAndOrderTheList) {
  const std::string a = sweep(), b = sweep(), c = sweep();
  for (const std::string& id : {a, b, c}) wait_done(id);
  Reply p = patch("/api/v1/sweeps/" + b, {{"name", "paper run"},
                                          {"notes", "first full run\nwith 2 lines"},
                                          {"tags", {"paper", "v1", "paper"}}});
  ASSERT_EQ(p.status, 200) << p.body;
  EXPECT_EQ(p.parsed()["name"], "paper run");
  EXPECT_EQ(p.parsed()["tags"], (json{"paper", "v1"}));  // duplicates dropped, order kept
  EXPECT_EQ(p.parsed()["notes"], "first full run\nwith 2 lines");
  ASSERT_EQ(patch("/api/v1/sweeps/" + c, {{"tags", {"v1"}}}).status, 200);
  // Only what is given changes.
  Reply only = patch("/api/v1/sweeps/" + b, {{"notes", ""}});
  EXPECT_EQ(only.parsed()["name"], "paper run");
  EXPECT_EQ(only.parsed()["tags"], (json{"paper", "v1"}));

  const json by_tag = server_->get("/api/v1/sweeps?tag=v1&order=desc").parsed();
  ASSERT_EQ(by_tag["total"], 2);
  EXPECT_EQ(std::to_string(by_tag["items"][0]["id"].get<int64_t>()), c);
  EXPECT_EQ(std::to_string(by_tag["items"][1]["id"].get<int64_t>()), b);
  const json newest = server_->get("/api/v1/sweeps?order=desc&limit=1").parsed();
  EXPECT_EQ(newest["total"], 3);
  EXPECT_EQ(std::to_string(newest["items"][0]["id"].get<int64_t>()), c);
  EXPECT_EQ(std::to_string(
                server_->get("/api/v1/sweeps?limit=1").parsed()["items"][0]["id"].get<int64_t>()),
            a);

  for (const auto& [body, field] :
       std::vector<std::pair<json, std::string>>{{{{"tags", {"ok", "not ok"}}}, "tags[1]"},
                                                 {{{"tags", {"-x"}}}, "tags[0]"},
                                                 {{{"tags", "paper"}}, "tags"},
                                                 {{{"notes", 3}}, "notes"},
                                                 {{{"colour", "red"}}, "colour"}}) {
    Reply r = patch("/api/v1/sweeps/" + a, body);
    EXPECT_EQ(r.status, 400) << body.dump() << " " << r.body;
    EXPECT_EQ(r.parsed()["error"]["field"], field) << r.body;
  }
  EXPECT_EQ(server_->get("/api/v1/sweeps?tag=a%20b").status, 400);
  EXPECT_EQ(server_->get("/api/v1/sweeps?order=newest").parsed()["error"]["field"], "order");
  EXPECT_EQ(patch("/api/v1/sweeps/999", {{"name", "x"}}).status, 404);
}

TEST_F(Housekeeping, DeleteRefusesRunningJobsThenRemovesRowsAndFolders) {
  const std::string busy = sweep(100000);
  ASSERT_TRUE(server_->wait_for("/api/v1/sweeps/" + busy,
                                [](const json& j) { return j["counts"]["running"] == 1; }));
  Reply refused = server_->request("DELETE", "/api/v1/sweeps/" + busy);
  EXPECT_EQ(refused.status, 409) << refused.body;
  EXPECT_EQ(refused.parsed()["error"]["field"], "id");
  EXPECT_NE(refused.parsed()["error"]["message"].get<std::string>().find("cancel them first"),
            std::string::npos);
  ASSERT_EQ(server_->post("/api/v1/sweeps/" + busy + "/cancel", json::object()).status, 200);
  wait_done(busy);

  const std::string done = sweep();
  wait_done(done);
  const int64_t job = server_->get("/api/v1/sweeps/" + done).parsed()["jobs"][0].get<int64_t>();
  const fs::path folder = dir_.path() / "data" / "jobs" / std::to_string(job);
  ASSERT_TRUE(fs::exists(folder / "model.safetensors"));
  Reply deleted = server_->request("DELETE", "/api/v1/sweeps/" + done);
  ASSERT_EQ(deleted.status, 200) << deleted.body;
  EXPECT_EQ(deleted.parsed()["deleted"]["jobs"], 1);
  EXPECT_FALSE(fs::exists(folder));
  EXPECT_EQ(server_->get("/api/v1/sweeps/" + done).status, 404);
  EXPECT_EQ(server_->get("/api/v1/jobs/" + std::to_string(job)).status, 404);
  EXPECT_EQ(server_->request("DELETE", "/api/v1/sweeps/" + done).status, 404);
  ASSERT_EQ(server_->request("DELETE", "/api/v1/sweeps/" + busy).status, 200);

  // A folder whose job is gone, as a crash between the commit and the removal leaves it, goes
  // at the next start; a job's own folder stays.
  const std::string kept = sweep();
  wait_done(kept);
  const int64_t kept_job =
      server_->get("/api/v1/sweeps/" + kept).parsed()["jobs"][0].get<int64_t>();
  ASSERT_EQ(server_->terminate(), 0);
  const fs::path orphan = dir_.path() / "data" / "jobs" / "4242";
  fs::create_directories(orphan);
  std::ofstream(orphan / "model.safetensors") << "left behind";
  ASSERT_TRUE(server_->start()) << server_->log();
  EXPECT_FALSE(fs::exists(orphan));
  EXPECT_TRUE(fs::exists(dir_.path() / "data" / "jobs" / std::to_string(kept_job)));
  EXPECT_EQ(server_->get("/api/v1/sweeps/" + kept).parsed()["state"], "succeeded");
}

TEST_F(Housekeeping, JobNamesNotesAndTagsFilterAndOrderTheJobList) {
  const std::string s = sweep();
  wait_done(s);
  const std::string other = sweep();
  wait_done(other);
  const std::string a =
      std::to_string(server_->get("/api/v1/sweeps/" + s).parsed()["jobs"][0].get<int64_t>());
  const std::string b =
      std::to_string(server_->get("/api/v1/sweeps/" + other).parsed()["jobs"][0].get<int64_t>());
  Reply p =
      patch("/api/v1/jobs/" + a,
            {{"name", "reference run"}, {"notes", "kept"}, {"tags", {"fig", "seed-0", "fig"}}});
  ASSERT_EQ(p.status, 200) << p.body;
  EXPECT_EQ(p.parsed()["name"], "reference run");
  EXPECT_EQ(p.parsed()["notes"], "kept");
  EXPECT_EQ(p.parsed()["tags"], (json{"fig", "seed-0"}));
  EXPECT_EQ(p.parsed()["state"], "succeeded");  // the job as GET /jobs/{id} shows it
  ASSERT_EQ(patch("/api/v1/jobs/" + b, {{"tags", {"fig"}}, {"name", nullptr}}).status, 200);
  const json shown = server_->get("/api/v1/jobs/" + a).parsed();
  EXPECT_EQ(shown["tags"], (json{"fig", "seed-0"}));
  EXPECT_EQ(shown["grid"], json::object());
  EXPECT_EQ(server_->get("/api/v1/jobs/" + b).parsed()["name"], "");

  const json by_tag = server_->get("/api/v1/jobs?tag=fig&order=desc").parsed();
  ASSERT_EQ(by_tag["total"], 2);
  EXPECT_EQ(std::to_string(by_tag["items"][0]["id"].get<int64_t>()), b);
  EXPECT_EQ(std::to_string(by_tag["items"][1]["id"].get<int64_t>()), a);
  EXPECT_EQ(server_->get("/api/v1/jobs?tag=seed-0").parsed()["total"], 1);
  EXPECT_EQ(std::to_string(server_->get("/api/v1/jobs?order=desc&limit=1")
                               .parsed()["items"][0]["id"]
                               .get<int64_t>()),
            b);
  EXPECT_EQ(std::to_string(
                server_->get("/api/v1/jobs?limit=1").parsed()["items"][0]["id"].get<int64_t>()),
            a);

  for (const auto& [body, field] :
       std::vector<std::pair<json, std::string>>{{{{"tags", {"ok", "not ok"}}}, "tags[1]"},
                                                 {{{"tags", "fig"}}, "tags"},
                                                 {{{"name", std::string(101, 'x')}}, "name"},
                                                 {{{"notes", 3}}, "notes"},
                                                 {{{"state", "failed"}}, "state"}}) {
    Reply r = patch("/api/v1/jobs/" + a, body);
    EXPECT_EQ(r.status, 400) << body.dump() << " " << r.body;
    EXPECT_EQ(r.parsed()["error"]["field"], field) << r.body;
  }
  EXPECT_EQ(server_->get("/api/v1/jobs?tag=a%20b").parsed()["error"]["field"], "tag");
  EXPECT_EQ(server_->get("/api/v1/jobs?order=newest").parsed()["error"]["field"], "order");
  EXPECT_EQ(patch("/api/v1/jobs/999", {{"name", "x"}}).status, 404);
}

TEST_F(Housekeeping, DatasetDeleteRefusedWhileASweepUsesItThenRowAndFolderGo) {
  const fs::path datasets = dir_.path() / "data" / "datasets";
  const std::string used = std::to_string(dataset_.get<int64_t>());
  const std::string s = sweep();
  wait_done(s);
  Reply refused = server_->request("DELETE", "/api/v1/datasets/" + used);
  EXPECT_EQ(refused.status, 409) << refused.body;
  EXPECT_EQ(refused.parsed()["error"]["code"], "conflict");
  EXPECT_EQ(refused.parsed()["error"]["field"], "id");
  EXPECT_NE(
      refused.parsed()["error"]["message"].get<std::string>().find("used by 1 sweep (" + s + ")"),
      std::string::npos)
      << refused.body;
  EXPECT_TRUE(fs::exists(datasets / used));
  EXPECT_EQ(server_->get("/api/v1/datasets/" + used).status, 200);

  Reply spare = server_->post("/api/v1/datasets", tiny_dataset(40, 2));
  ASSERT_EQ(spare.status, 201) << spare.body;
  const std::string id = std::to_string(spare.parsed()["id"].get<int64_t>());
  ASSERT_TRUE(fs::exists(datasets / id / "manifest.json"));
  Reply deleted = server_->request("DELETE", "/api/v1/datasets/" + id);
  ASSERT_EQ(deleted.status, 200) << deleted.body;
  EXPECT_EQ(deleted.parsed()["deleted"]["dataset"], spare.parsed()["id"]);
  EXPECT_FALSE(fs::exists(datasets / id));
  EXPECT_EQ(server_->get("/api/v1/datasets/" + id).status, 404);
  EXPECT_EQ(server_->request("DELETE", "/api/v1/datasets/" + id).status, 404);
  EXPECT_EQ(server_->get("/api/v1/datasets").parsed()["total"], 1);

  // Once its sweep is deleted, the dataset can go.
  ASSERT_EQ(server_->request("DELETE", "/api/v1/sweeps/" + s).status, 200);
  ASSERT_EQ(server_->request("DELETE", "/api/v1/datasets/" + used).status, 200);
  EXPECT_FALSE(fs::exists(datasets / used));

  // A dataset folder whose row is gone, as a crash between the commit and the removal leaves
  // it, goes at the next start; a dataset's own folder stays.
  Reply kept = server_->post("/api/v1/datasets", tiny_dataset(40, 3));
  ASSERT_EQ(kept.status, 201) << kept.body;
  const std::string kept_id = std::to_string(kept.parsed()["id"].get<int64_t>());
  ASSERT_EQ(server_->terminate(), 0);
  const fs::path orphan = datasets / "4242";
  fs::create_directories(orphan);
  std::ofstream(orphan / "manifest.json") << "{}";
  ASSERT_TRUE(server_->start()) << server_->log();
  EXPECT_FALSE(fs::exists(orphan));
  EXPECT_TRUE(fs::exists(datasets / kept_id / "manifest.json"));
  EXPECT_EQ(server_->get("/api/v1/datasets/" + kept_id + "/trajectories").status, 200);
}

}  // namespace
}  // namespace phri::testing
