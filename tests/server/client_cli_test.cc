// The phri client subcommands (submit, list, show, wait, table, cancel, download) against a
// real server, including a grid sweep, a wrong token and a server that is down.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "server_harness.h"

namespace phri::testing {
namespace {

using CliRun = CommandResult;

class ClientCli : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = std::make_unique<ServerProcess>(
        dir_.path() / "data", std::vector<std::string>{"--jobs", "2", "--token", "s3cret"});
    ASSERT_TRUE(server_->start()) << server_->log();
    url_ = "http://127.0.0.1:" + std::to_string(server_->port());
  }

  // phri ARGS with PHRI_URL and PHRI_TOKEN set as given (empty: unset).
  CliRun phri(const std::string& args, const std::string& token = "s3cret",
              const std::string& url = "") const {
    const std::string err = dir_.file("client-stderr.txt");
    std::string env = "PHRI_URL='" + (url.empty() ? url_ : url) + "' ";
    env += token.empty() ? "PHRI_TOKEN= " : "PHRI_TOKEN='" + token + "' ";
    return run_shell(env + phri_binary() + " " + args, err);
  }

  int64_t dataset() {
    Reply created =
        server_->post("/api/v1/datasets", tiny_dataset(61), {{"Authorization", "Bearer s3cret"}});
    EXPECT_EQ(created.status, 201) << created.body;
    return created.parsed()["id"].get<int64_t>();
  }

  ScratchDir dir_{"client-cli"};
  std::unique_ptr<ServerProcess> server_;
  std::string url_;
};

TEST_F(ClientCli, SubmitWaitTableAndDownload) {
  const std::string id = std::to_string(dataset());
  CliRun submitted = phri("submit --dataset " + id +
                          " --preset smoke --conditions +D+A+C,-D-A-C --num-seeds 2 --name cli "
                          "--set epochs=1");
  ASSERT_EQ(submitted.code, 0) << submitted.err;
  const std::string sweep = submitted.out.substr(0, submitted.out.find('\n'));
  ASSERT_FALSE(sweep.empty());

  CliRun waited = phri("wait " + sweep + " --interval 0.2 --timeout 120");
  ASSERT_EQ(waited.code, 0) << waited.err;
  EXPECT_NE(waited.err.find("succeeded, 4/4 jobs done"), std::string::npos) << waited.err;

  CliRun table = phri("table " + sweep);
  ASSERT_EQ(table.code, 0) << table.err;
  EXPECT_NE(table.out.find("+D+A+C"), std::string::npos) << table.out;
  EXPECT_NE(table.out.find("persistence"), std::string::npos) << table.out;  // baseline rows
  CliRun table_json = phri("table " + sweep + " --json");
  ASSERT_EQ(table_json.code, 0);
  EXPECT_EQ(json::parse(table_json.out)["rows"].size(), 2u);

  CliRun jobs = phri("list jobs --filter sweep_id=" + sweep + " --json");
  ASSERT_EQ(jobs.code, 0) << jobs.err;
  const json list = json::parse(jobs.out);
  ASSERT_EQ(list.size(), 4u);
  const std::string job = std::to_string(list[0]["id"].get<int64_t>());
  EXPECT_EQ(json::parse(phri("show job " + job).out)["state"], "succeeded");
  EXPECT_EQ(phri("list sweeps").out.find(sweep + "\tsucceeded\tcli"), 0u);

  const std::string ckpt = dir_.file("model.safetensors");
  CliRun dl = phri("download " + job + " --out " + ckpt);
  ASSERT_EQ(dl.code, 0) << dl.err;
  std::ifstream f(ckpt, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_GT(bytes.size(), 8u);
  EXPECT_NE(bytes.find("phri-checkpoint/1"), std::string::npos);
  CliRun csv = phri("download " + job + " --what metrics.csv");
  ASSERT_EQ(csv.code, 0);
  EXPECT_EQ(csv.out.rfind("epoch,loss,", 0), 0u) << csv.out;
}

TEST_F(ClientCli, RefusalsAndFailuresHaveExitCodesAndMessages) {
  const std::string id = std::to_string(dataset());
  // The API's message and field, exit 2.
  CliRun bad = phri("submit --dataset " + id + " --preset smoke --set lr=-1");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("config.lr"), std::string::npos) << bad.err;
  // A wrong token: 401, exit 2; reads need the token too, and the client sends it on them.
  CliRun wrong = phri("submit --dataset " + id + " --preset smoke", "not-it");
  EXPECT_EQ(wrong.code, 2);
  EXPECT_NE(wrong.err.find("401"), std::string::npos) << wrong.err;
  CliRun unread = phri("list datasets", "");
  EXPECT_EQ(unread.code, 2);
  EXPECT_NE(unread.err.find("401"), std::string::npos) << unread.err;
  EXPECT_EQ(phri("list datasets").code, 0);
  // Unknown ids: 404, exit 2.
  CliRun missing = phri("show sweep 999");
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.err.find("404"), std::string::npos) << missing.err;
  // A server that is down: exit 1, saying so.
  CliRun down = phri("list sweeps", "s3cret", "http://127.0.0.1:9");
  EXPECT_EQ(down.code, 1);
  EXPECT_NE(down.err.find("cannot reach the server at http://127.0.0.1:9"), std::string::npos)
      << down.err;
  // No dataset named: refused before any request.
  EXPECT_EQ(phri("submit --preset smoke").code, 2);
  // Cancel of a finished job is a 409.
  CliRun submitted =
      phri("submit --dataset " + id + " --preset smoke --conditions +D+A+C --seeds 1 --wait");
  ASSERT_EQ(submitted.code, 0) << submitted.err;
  const std::string sweep = submitted.out.substr(0, submitted.out.find('\n'));
  const json jobs = json::parse(phri("list jobs --filter sweep_id=" + sweep + " --json").out);
  CliRun cancel = phri("cancel job " + std::to_string(jobs[0]["id"].get<int64_t>()));
  EXPECT_EQ(cancel.code, 2);
  EXPECT_NE(cancel.err.find("409"), std::string::npos) << cancel.err;
}

// `phri wait` keeps polling while the server gives no answer: stopped, then started again on
// the same port, it finds the sweep there; with --reconnect 0, or past --reconnect, it gives up.
TEST_F(ClientCli, WaitRidesOutAServerRestart) {
  const std::string id = std::to_string(dataset());
  CliRun submitted =
      phri("submit --dataset " + id + " --preset smoke --conditions +D+A+C --seeds 1 --wait");
  ASSERT_EQ(submitted.code, 0) << submitted.err;
  const std::string sweep = submitted.out.substr(0, submitted.out.find('\n'));
  const int port = server_->port();
  ASSERT_EQ(server_->terminate(), 0) << server_->log();

  CliRun at_once = phri("wait " + sweep + " --interval 0.1 --reconnect 0");
  EXPECT_EQ(at_once.code, 1);
  EXPECT_NE(at_once.err.find("cannot reach the server"), std::string::npos) << at_once.err;
  CliRun gave_up = phri("wait " + sweep + " --interval 0.1 --reconnect 0.5");
  EXPECT_EQ(gave_up.code, 1);
  EXPECT_NE(gave_up.err.find("trying again for up to 0.5 s"), std::string::npos) << gave_up.err;
  EXPECT_NE(gave_up.err.find("no answer from the server at " + url_ + " for 0.5 s"),
            std::string::npos)
      << gave_up.err;

  CliRun waited;
  std::thread follower(
      [&] { waited = phri("wait " + sweep + " --interval 0.1 --reconnect 120 --timeout 240"); });
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  server_->set_port(port);
  const bool restarted = server_->start();
  follower.join();
  ASSERT_TRUE(restarted) << server_->log();
  ASSERT_EQ(waited.code, 0) << waited.err;
  EXPECT_NE(waited.err.find("sweep " + sweep + ": no answer from the server"), std::string::npos)
      << waited.err;
  EXPECT_NE(waited.err.find("the server answers again"), std::string::npos) << waited.err;
  EXPECT_NE(waited.err.find("succeeded, 1/1 jobs done"), std::string::npos) << waited.err;
}

TEST_F(ClientCli, GridSweepFromFlagsAndItsTableWithAColumnPerGridKey) {
  const std::string id = std::to_string(dataset());
  CliRun submitted = phri("submit --dataset " + id +
                          " --preset smoke --conditions +D+A+C,-D-A-C --seeds 0 --grid "
                          "n_rc=20,40 --grid hidden=8 --wait --key grid-1");
  ASSERT_EQ(submitted.code, 0) << submitted.err;
  const std::string sweep = submitted.out.substr(0, submitted.out.find('\n'));
  // The same body with the same key: the same sweep; another body with it: refused (409).
  CliRun again = phri("submit --dataset " + id +
                      " --preset smoke --conditions +D+A+C,-D-A-C --seeds 0 --grid n_rc=20,40 "
                      "--grid hidden=8 --key grid-1");
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_EQ(again.out.substr(0, again.out.find('\n')), sweep);
  CliRun other = phri("submit --dataset " + id + " --preset smoke --seeds 0 --key grid-1");
  EXPECT_EQ(other.code, 2);
  EXPECT_NE(other.err.find("409"), std::string::npos) << other.err;
  EXPECT_EQ(json::parse(phri("list sweeps --json").out).size(), 1u);
  const json shown = json::parse(phri("show sweep " + sweep).out);
  EXPECT_EQ(shown["grid"], (json{{"hidden", {8}}, {"n_rc", {20, 40}}}));
  EXPECT_EQ(shown["jobs"].size(), 4u);

  CliRun table = phri("table " + sweep);
  ASSERT_EQ(table.code, 0) << table.err;
  std::vector<std::string> rows;
  std::stringstream in(table.out);
  for (std::string l; std::getline(in, l);) rows.push_back(l);
  ASSERT_GE(rows.size(), 5u) << table.out;
  std::stringstream head(rows[0]);
  std::vector<std::string> columns;
  for (std::string c; head >> c;) columns.push_back(c);
  ASSERT_GE(columns.size(), 4u) << rows[0];
  EXPECT_EQ(columns[1], "hidden");
  EXPECT_EQ(columns[2], "n_rc");
  EXPECT_EQ(columns[3], "n");
  // The conditions in the order given, each at n_rc 20 then 40.
  const std::vector<std::string> starts = {"+D+A+C", "+D+A+C", "-D-A-C", "-D-A-C"};
  const std::vector<std::string> n_rc = {"20", "40", "20", "40"};
  for (size_t i = 0; i < 4; ++i) {
    std::stringstream row(rows[1 + i]);
    std::string condition, hidden, point, n;
    row >> condition >> hidden >> point >> n;
    EXPECT_EQ(condition, starts[i]) << rows[1 + i];
    EXPECT_EQ(hidden, "8") << rows[1 + i];
    EXPECT_EQ(point, n_rc[i]) << rows[1 + i];
    EXPECT_EQ(n, "1") << rows[1 + i];
  }
  CliRun csv = phri("table " + sweep + " --csv");
  ASSERT_EQ(csv.code, 0) << csv.err;
  EXPECT_EQ(csv.out.rfind("condition,hidden,n_rc,n,", 0), 0u) << csv.out;
  // The job list names each job's grid point.
  CliRun jobs = phri("list jobs --filter sweep_id=" + sweep);
  ASSERT_EQ(jobs.code, 0) << jobs.err;
  EXPECT_NE(jobs.out.find("\thidden=8\tn_rc=20\n"), std::string::npos) << jobs.out;
  EXPECT_NE(jobs.out.find("\thidden=8\tn_rc=40\n"), std::string::npos) << jobs.out;
  // A grid key the server refuses: its field, exit 2.
  CliRun bad = phri("submit --dataset " + id + " --preset smoke --grid n_rc=20,x");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("grid.n_rc[1]"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace phri::testing
