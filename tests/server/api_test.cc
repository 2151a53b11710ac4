// The API over the real binary: every route's happy path on a tiny simulated dataset and the
// smoke preset — datasets (simulate, import, read, download), a sweep run to the end with its
// table, curves, latents and checkpoints, idempotent creation, paging and filters, health,
// OpenAPI, Prometheus metrics and the dashboard.
#include <archive.h>
#include <archive_entry.h>
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <set>

#include "api/api.h"
#include "phri/train_config.h"
#include "raw_http.h"
#include "server_harness.h"

namespace phri::testing {
namespace {

// A .tar.gz of files (name → bytes), made with libarchive.
std::string tar_gz(const std::vector<std::pair<std::string, std::string>>& files) {
  std::vector<char> buffer(size_t{4} << 20);
  size_t used = 0;
  archive* a = archive_write_new();
  archive_write_add_filter_gzip(a);
  archive_write_set_format_pax_restricted(a);
  archive_write_open_memory(a, buffer.data(), buffer.size(), &used);
  for (const auto& [name, bytes] : files) {
    archive_entry* e = archive_entry_new();
    archive_entry_set_pathname(e, name.c_str());
    archive_entry_set_size(e, static_cast<la_int64_t>(bytes.size()));
    archive_entry_set_filetype(e, AE_IFREG);
    archive_entry_set_perm(e, 0644);
    archive_write_header(a, e);
    archive_write_data(a, bytes.data(), bytes.size());
    archive_entry_free(e);
  }
  archive_write_close(a);
  archive_write_free(a);
  return std::string(buffer.data(), used);
}

std::string csv(int rows, double offset) {
  std::string out = "o0,o1,a0\n";
  for (int r = 0; r < rows; ++r) {
    out += std::to_string(offset + r * 0.5) + "," + std::to_string(offset - r) + "," +
           std::to_string(r % 3 == 0 ? 0.25 : -0.125) + "\n";
  }
  return out;
}

std::string manifest() {
  return json{{"name", "handmade"},
              {"dt", 0.05},
              {"obs_dim", 2},
              {"act_dim", 1},
              {"trajectories",
               {{{"file", "a.csv"},
                 {"split", "train"},
                 {"labels", {{"motion", "rotation"}, {"arm", "left"}, {"speed", "slow"}}}},
                {{"file", "b.csv"},
                 {"split", "test"},
                 {"labels", {{"motion", "swinging"}, {"arm", "right"}, {"speed", "fast"}}}}}}}
      .dump();
}

class ApiTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = std::make_unique<ServerProcess>(dir_.path() / "data",
                                              std::vector<std::string>{"--jobs", "2"});
    ASSERT_TRUE(server_->start()) << server_->log();
  }
  int64_t tiny(int steps = 60) {
    Reply r = server_->post("/api/v1/datasets", tiny_dataset(steps));
    EXPECT_EQ(r.status, 201) << r.body;
    return r.parsed().value("id", int64_t{0});
  }
  ScratchDir dir_{"api"};
  std::unique_ptr<ServerProcess> server_;
};

TEST_F(ApiTest, HealthOpenApiMetricsAndDashboard) {
  Reply health = server_->get("/api/v1/health");
  ASSERT_EQ(health.status, 200);
  EXPECT_EQ(health.parsed()["status"], "ok");
  EXPECT_EQ(health.parsed()["version"], PHRI_VERSION);

  Reply doc = server_->get("/api/v1/openapi.json");
  ASSERT_EQ(doc.status, 200);
  const json paths = doc.parsed()["paths"];
  size_t operations = 0;
  for (const server::Api::Route& route : server::Api::routes()) {
    std::string method = route.method;
    for (char& c : method) c = static_cast<char>(std::tolower(c));
    ASSERT_TRUE(paths.contains(route.path)) << route.path;
    ASSERT_TRUE(paths[route.path].contains(method)) << route.method << " " << route.path;
    const json& op = paths[route.path][method];
    EXPECT_NE(op["summary"].get<std::string>().find(' '), std::string::npos) << route.path;
    EXPECT_TRUE(op.contains("responses"));
    ++operations;
  }
  size_t documented = 0;
  for (const auto& [path, ops] : paths.items()) documented += ops.size();
  EXPECT_EQ(documented, operations);  // nothing described that is not served
  EXPECT_TRUE(paths["/api/v1/sweeps"]["post"].contains("requestBody"));

  Reply metrics = server_->get("/metrics");
  ASSERT_EQ(metrics.status, 200);
  EXPECT_NE(metrics.header("Content-Type").find("text/plain"), std::string::npos);
  for (const char* name :
       {"phri_jobs{state=\"queued\"}", "phri_queue_depth", "phri_training_sample_steps_per_second",
        "phri_http_requests_total{route=\"/api/v1/health\",method=\"GET\",status=\"200\"} 1",
        "phri_http_request_duration_seconds_bucket{route=\"/api/v1/health\",le=\"+Inf\"} 1"}) {
    EXPECT_NE(metrics.body.find(name), std::string::npos) << name << "\n" << metrics.body;
  }

  Reply fr =
      server_->get("/api/v1/reservoir/free-response?kind=crc&n=100&inputs=2&seed=3&sample=4");
  ASSERT_EQ(fr.status, 200) << fr.body;
  const json f = fr.parsed();
  EXPECT_EQ(f["traces"].size(), 4u);
  EXPECT_EQ(f["traces"][0].size(), 500u);
  EXPECT_EQ(f["spectrum_free"].size(), f["frequencies"].size());
  EXPECT_GT(f["ratio"].get<double>(), 0.0);
  const json rc =
      server_->get("/api/v1/reservoir/free-response?kind=rc&n=100&inputs=2&seed=3").parsed();
  EXPECT_LT(rc["ratio"].get<double>(), f["ratio"].get<double>());  // RC decays, CRC does not

  if (fs::exists(PHRI_SOURCE_DIR "/web/index.html")) {
    Reply page = server_->get("/");
    EXPECT_EQ(page.status, 200);
    EXPECT_NE(page.header("Content-Type").find("text/html"), std::string::npos);
  }
}

TEST_F(ApiTest, SimulatedDatasetListReadDownload) {
  Reply created = server_->post("/api/v1/datasets", tiny_dataset(60));
  ASSERT_EQ(created.status, 201) << created.body;
  const json d = created.parsed();
  EXPECT_EQ(d["trajectories"], 24);
  EXPECT_EQ(d["splits"], (json{{"train", 8}, {"val", 8}, {"test", 8}}));
  EXPECT_EQ(d["obs_dim"], 60);
  EXPECT_EQ(d["act_dim"], 3);
  EXPECT_EQ(d["simulator"]["steps"], 60);
  EXPECT_EQ(d["name"], "tiny");
  const std::string base = "/api/v1/datasets/" + std::to_string(d["id"].get<int64_t>());
  EXPECT_EQ(created.header("Location"), base);

  Reply list = server_->get("/api/v1/datasets");
  ASSERT_EQ(list.status, 200);
  EXPECT_EQ(list.parsed()["total"], 1);
  EXPECT_EQ(list.parsed()["items"][0]["id"], d["id"]);
  EXPECT_EQ(server_->get(base).parsed(), d);

  Reply page = server_->get(base + "/trajectories?limit=5&offset=20");
  ASSERT_EQ(page.status, 200);
  EXPECT_EQ(page.parsed()["total"], 24);
  ASSERT_EQ(page.parsed()["items"].size(), 4u);
  const json first = page.parsed()["items"][0];
  EXPECT_EQ(first["index"], 20);
  EXPECT_EQ(first["steps"], 60);
  EXPECT_TRUE(first["labels"].contains("motion"));

  Reply traj = server_->get(base + "/trajectories/3");
  ASSERT_EQ(traj.status, 200);
  EXPECT_EQ(traj.parsed()["obs"].size(), 60u);
  EXPECT_EQ(traj.parsed()["obs"][0].size(), 60u);
  EXPECT_EQ(traj.parsed()["act"][0].size(), 3u);

  Reply file = server_->get(base + "/trajectories/3.csv");
  ASSERT_EQ(file.status, 200);
  EXPECT_EQ(file.body.rfind("o0,o1,", 0), 0u);
  EXPECT_EQ(std::count(file.body.begin(), file.body.end(), '\n'), 61);
  EXPECT_NE(file.header("Content-Disposition").find(".csv"), std::string::npos);
}

// An import keeps the index its validation read: what the trajectory routes answer from it
// equals what they answer from the folder after a restart.
TEST_F(ApiTest, AnImportsIndexEqualsTheFoldersAfterARestart) {
  Reply r = server_->request(
      "POST", "/api/v1/datasets/import?name=renamed",
      tar_gz({{"manifest.json", manifest()}, {"a.csv", csv(5, 1.0)}, {"b.csv", csv(4, -2.0)}}),
      "application/gzip");
  ASSERT_EQ(r.status, 201) << r.body;
  const std::string base = "/api/v1/datasets/" + std::to_string(r.parsed()["id"].get<int64_t>());
  const std::vector<std::string> paths = {base + "/trajectories", base + "/trajectories/0",
                                          base + "/trajectories/1", base + "/trajectories/1.csv"};
  std::vector<std::string> primed;
  for (const std::string& path : paths) {
    Reply a = server_->get(path);
    EXPECT_EQ(a.status, 200) << path << " " << a.body;
    primed.push_back(a.body);
  }
  ASSERT_EQ(server_->terminate(), 0);
  ASSERT_TRUE(server_->start()) << server_->log();
  for (size_t i = 0; i < paths.size(); ++i) {
    EXPECT_EQ(server_->get(paths[i]).body, primed[i]) << paths[i];
  }
}

TEST_F(ApiTest, ImportsAFolderSentAsTarGz) {
  const std::string a = csv(5, 1.0);
  const std::string body =
      tar_gz({{"set/manifest.json", manifest()}, {"set/a.csv", a}, {"set/b.csv", csv(4, -2.0)}});
  Reply r =
      server_->request("POST", "/api/v1/datasets/import?name=imported", body, "application/gzip");
  ASSERT_EQ(r.status, 201) << r.body;
  const json d = r.parsed();
  EXPECT_EQ(d["name"], "imported");
  EXPECT_EQ(d["source"], "import");
  EXPECT_EQ(d["trajectories"], 2);
  EXPECT_EQ(d["obs_dim"], 2);
  const std::string base = "/api/v1/datasets/" + std::to_string(d["id"].get<int64_t>());
  Reply file = server_->get(base + "/trajectories/0.csv");
  ASSERT_EQ(file.status, 200);
  EXPECT_EQ(file.body, a);  // the bytes as imported
  EXPECT_EQ(server_->get(base + "/trajectories/1").parsed()["split"], "test");

  // Files at the archive's top work as well.
  Reply flat = server_->request(
      "POST", "/api/v1/datasets/import",
      tar_gz({{"manifest.json", manifest()}, {"a.csv", a}, {"b.csv", csv(4, -2.0)}}),
      "application/gzip");
  EXPECT_EQ(flat.status, 201) << flat.body;
  EXPECT_EQ(flat.parsed()["name"], "handmade");

  struct Bad {
    std::string body, type, code;
  };
  const std::vector<Bad> bad = {
      {"not an archive", "application/gzip", "invalid_archive"},
      {"", "application/gzip", "invalid_archive"},
      {tar_gz({{"../evil.csv", a}}), "application/gzip", "invalid_archive"},
      {tar_gz({{"/abs/manifest.json", manifest()}}), "application/gzip", "invalid_archive"},
      {tar_gz({{"a.csv", a}}), "application/gzip", "invalid_archive"},
      {tar_gz({{"manifest.json", manifest()}, {"a.csv", "o0,o1,a0\n1,x,2\n"}, {"b.csv", a}}),
       "application/gzip", "invalid_dataset"},
      {tar_gz({{"manifest.json", "{"}}), "application/gzip", "invalid_dataset"},
      {"{}", "application/json", "unsupported_media_type"},
  };
  for (const Bad& b : bad) {
    Reply e = server_->request("POST", "/api/v1/datasets/import", b.body, b.type);
    EXPECT_GE(e.status, 400) << b.code;
    EXPECT_LT(e.status, 500) << b.code << ": " << e.body;
    EXPECT_EQ(e.parsed()["error"]["code"], b.code) << e.body;
  }
  EXPECT_FALSE(fs::exists(dir_.path() / "evil.csv"));
  EXPECT_FALSE(fs::exists(dir_.path() / "data" / "evil.csv"));
  EXPECT_EQ(server_->get("/api/v1/datasets").parsed()["total"], 2);
}

// The import reads its body as it arrives: a chunked upload (no Content-Length) imports, and an
// import refused before its body is read still reads the body, so that the connection carries
// the next request. No upload file stays behind in the data folder.
TEST_F(ApiTest, ImportStreamsItsBodyAndKeepsTheConnection) {
  const std::string body = tar_gz(
      {{"set/manifest.json", manifest()}, {"set/a.csv", csv(5, 1.0)}, {"set/b.csv", csv(4, -2.0)}});
  std::string chunked =
      "POST /api/v1/datasets/import?name=chunked HTTP/1.1\r\nHost: 127.0.0.1\r\n"
      "Content-Type: application/gzip\r\nTransfer-Encoding: chunked\r\n\r\n";
  for (size_t at = 0; at < body.size(); at += 100) {
    const std::string part = body.substr(at, 100);
    char size[16];
    std::snprintf(size, sizeof size, "%zx\r\n", part.size());
    chunked += size + part + "\r\n";
  }
  chunked += "0\r\n\r\n";
  RawConnection c(server_->port());
  ASSERT_TRUE(c.send(chunked));
  RawReply imported = c.read_reply(30);
  ASSERT_EQ(imported.status, 201) << imported.head << imported.body;
  const json d = json::parse(imported.body);
  EXPECT_EQ(d["name"], "chunked");
  EXPECT_EQ(d["trajectories"], 2);

  // Refused on its Content-Type, with a body: the same connection then answers the next request.
  ASSERT_TRUE(
      c.send("POST /api/v1/datasets/import HTTP/1.1\r\nHost: 127.0.0.1\r\n"
             "Content-Type: text/plain\r\nContent-Length: " +
             std::to_string(body.size()) + "\r\n\r\n" + body));
  RawReply refused = c.read_reply(30);
  EXPECT_EQ(refused.status, 415) << refused.head;
  ASSERT_TRUE(c.send("GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"));
  EXPECT_EQ(c.read_reply(30).status, 200);

  const fs::path tmp = dir_.path() / "data" / "tmp";
  if (fs::exists(tmp)) {
    for (const auto& entry : fs::directory_iterator(tmp)) {
      EXPECT_EQ(entry.path().filename().string().find("import"), std::string::npos) << entry.path();
    }
  }
}

TEST_F(ApiTest, SmokeSweepRunsToTheEndAndItsResultsDownload) {
  const int64_t ds = tiny();
  const json body = {{"name", "smoke"},
                     {"dataset_id", ds},
                     {"preset", "smoke"},
                     {"conditions", {"-D-A-C", "+D+A+C"}},
                     {"seeds", {3, 5}}};
  Reply created = server_->post("/api/v1/sweeps", body);
  ASSERT_EQ(created.status, 201) << created.body;
  const json sweep = created.parsed();
  ASSERT_EQ(sweep["jobs"].size(), 4u);
  EXPECT_EQ(sweep["config"]["n_rc"], 50);
  EXPECT_EQ(sweep["seeds"], (json{3, 5}));
  const std::string base = "/api/v1/sweeps/" + std::to_string(sweep["id"].get<int64_t>());
  ASSERT_TRUE(server_->wait_for(
      base, [](const json& s) { return s["state"] == "succeeded"; }, 120))
      << server_->get(base).body << server_->log();

  const json done = server_->get(base).parsed();
  EXPECT_EQ(done["counts"]["succeeded"], 4);
  EXPECT_DOUBLE_EQ(done["progress"].get<double>(), 1.0);
  EXPECT_EQ(done["eta_seconds"], 0);
  EXPECT_FALSE(done["finished_at"].is_null());

  Reply curves = server_->get(base + "/curves");
  ASSERT_EQ(curves.status, 200);
  ASSERT_EQ(curves.parsed()["conditions"].size(), 2u);
  const json c0 = curves.parsed()["conditions"][0];
  EXPECT_EQ(c0["condition"], "-D-A-C");
  EXPECT_EQ(c0["epochs"], (json{1}));
  EXPECT_EQ(c0["n"], (json{2}));
  EXPECT_TRUE(c0["obs_mse"]["mean"][0].is_number());

  Reply table = server_->get(base + "/table");
  ASSERT_EQ(table.status, 200) << table.body;
  const json rows = table.parsed()["rows"];
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0]["condition"], "-D-A-C");
  EXPECT_EQ(rows[0]["n"], 2);
  for (const char* column : {"action_mse", "obs_mse", "policy_mse"}) {
    for (const char* stat : {"mean", "median", "std"}) {
      EXPECT_TRUE(rows[0][column][stat].is_number()) << column << " " << stat;
    }
  }
  for (const char* p : {"p_action", "p_obs", "p_policy"}) {
    EXPECT_TRUE(rows[0][p].is_number()) << p;
    EXPECT_TRUE(rows[1][p].is_null()) << p;  // +D+A+C is the reference
  }
  EXPECT_TRUE(table.parsed()["best"]["obs_mse"].is_string());
  // Every metric as a column of its own, named in order, with p and the Hodges-Lehmann shift.
  const json metrics_in_order = table.parsed()["metrics"];
  ASSERT_GE(metrics_in_order.size(), 3u);
  EXPECT_EQ(metrics_in_order[0], "action_mse");
  EXPECT_EQ(metrics_in_order[1], "obs_mse");
  EXPECT_EQ(metrics_in_order[2], "policy_mse");
  for (const json& metric : metrics_in_order) {
    const std::string name = metric.get<std::string>();
    const json& column = rows[0][name];
    for (const char* key : {"mean", "median", "std", "p", "hl"}) {
      EXPECT_TRUE(column.contains(key)) << name << " " << key;
    }
    EXPECT_TRUE(rows[1][name]["p"].is_null()) << name;  // the reference row
    EXPECT_TRUE(rows[1][name]["hl"].is_null()) << name;
    EXPECT_TRUE(table.parsed()["best"].contains(name));
  }
  // The one-step metrics have values on this dataset (the open-loop ones need longer
  // trajectories).
  for (const char* name : {"action_mse", "obs_mse", "policy_mse"}) {
    const json& column = rows[0][name];
    for (const char* stat : {"mean", "median", "std"}) EXPECT_TRUE(column[stat].is_number());
    // 2 seeds against 2: exact, and never below 2/C(4, 2) = 1/3.
    ASSERT_TRUE(column["p"].is_number()) << name;
    EXPECT_GE(column["p"].get<double>(), 1.0 / 3.0 - 1e-12) << name;
    EXPECT_TRUE(column["hl"]["shift"].is_number()) << name;
    // No 95% interval exists for 2 against 2: both ends unbounded.
    EXPECT_TRUE(column["hl"]["low"].is_null()) << name;
    EXPECT_TRUE(column["hl"]["high"].is_null()) << name;
  }
  EXPECT_EQ(rows[0]["p_obs"], rows[0]["obs_mse"]["p"]);

  Reply jobs = server_->get("/api/v1/jobs?sweep_id=" + std::to_string(sweep["id"].get<int64_t>()) +
                            "&state=succeeded&limit=3");
  ASSERT_EQ(jobs.status, 200);
  EXPECT_EQ(jobs.parsed()["total"], 4);
  EXPECT_EQ(jobs.parsed()["items"].size(), 3u);

  const std::string job = "/api/v1/jobs/" + std::to_string(sweep["jobs"][3].get<int64_t>());
  const json j = server_->get(job).parsed();
  EXPECT_EQ(j["condition"], "+D+A+C");
  EXPECT_EQ(j["seed"], 5);
  EXPECT_EQ(j["state"], "succeeded");
  EXPECT_EQ(j["epoch"], 1);
  EXPECT_EQ(j["epochs"], 1);
  EXPECT_TRUE(j["error"].is_null());
  EXPECT_TRUE(j["test"]["obs_mse"].is_number());
  // One epoch: the best validation epoch is the last, with the same test metrics.
  EXPECT_EQ(j["best_epoch"], 1);
  EXPECT_EQ(j["best_test"], j["test"]);

  const json metrics = server_->get(job + "/metrics").parsed();
  ASSERT_EQ(metrics["epochs"].size(), 1u);
  EXPECT_EQ(metrics["test"], j["test"]);
  EXPECT_EQ(metrics["best_epoch"], 1);
  EXPECT_EQ(metrics["best_test"], j["test"]);
  EXPECT_TRUE(metrics["epochs"][0]["val_loss"].is_number());
  // The table of the best epochs' checkpoints is the last ones' here; anything but last or best
  // is refused by name.
  EXPECT_EQ(server_->get(base + "/table?checkpoint=best").body, table.body);
  EXPECT_EQ(server_->get(base + "/table?checkpoint=last").body, table.body);
  Reply bad_choice = server_->get(base + "/table?checkpoint=first");
  EXPECT_EQ(bad_choice.status, 400);
  EXPECT_EQ(bad_choice.parsed()["error"]["field"], "checkpoint");
  EXPECT_EQ(server_->get(base + "/table.csv?checkpoint=best").status, 200);
  EXPECT_EQ(server_->get(base + "/open-loop?checkpoint=best").status, 200);
  EXPECT_TRUE(metrics["epochs"][0]["val"]["action_mse"].is_number());
  Reply metrics_csv = server_->get(job + "/metrics.csv");
  ASSERT_EQ(metrics_csv.status, 200);
  EXPECT_EQ(
      metrics_csv.body.rfind("epoch,loss,val_obs_mse,val_action_mse,val_policy_mse,seconds,"
                             "val_rollout_obs_mse_k1,val_rollout_obs_mse_k10,"
                             "val_rollout_obs_mse_k30,val_dyn_rollout_obs_mse_k1,"
                             "val_dyn_rollout_obs_mse_k10,val_dyn_rollout_obs_mse_k30,val_loss"
                             "\n1,",
                             0),
      0u)
      << metrics_csv.body;

  const json latent = server_->get(job + "/latent").parsed();
  EXPECT_EQ(latent["state_dim"], 3);
  ASSERT_EQ(latent["trajectories"].size(), 8u);  // the test split
  EXPECT_EQ(latent["trajectories"][0]["split"], "test");
  EXPECT_EQ(latent["trajectories"][0]["states"].size(), 59u);  // t = 0 … T-2
  EXPECT_EQ(latent["trajectories"][0]["states"][0].size(), 3u);
  EXPECT_EQ(server_->get(job + "/latent?split=all").parsed()["trajectories"].size(), 24u);
  Reply tsv = server_->get(job + "/latent.tsv");
  ASSERT_EQ(tsv.status, 200);
  EXPECT_EQ(std::count(tsv.body.begin(), tsv.body.end(), '\n'), 8 * 59);
  Reply meta = server_->get(job + "/latent-meta.tsv");
  ASSERT_EQ(meta.status, 200);
  EXPECT_EQ(meta.body.rfind("trajectory\tsplit\tstep\tcondition\t", 0), 0u);
  EXPECT_EQ(std::count(meta.body.begin(), meta.body.end(), '\n'), 1 + 8 * 59);

  Reply ckpt = server_->get(job + "/checkpoint");
  ASSERT_EQ(ckpt.status, 200) << ckpt.body;
  EXPECT_EQ(ckpt.header("Content-Type"), "application/octet-stream");
  EXPECT_NE(ckpt.header("Content-Disposition").find(".safetensors"), std::string::npos);
  const std::string etag = ckpt.header("ETag");
  ASSERT_FALSE(etag.empty());
  ASSERT_GT(ckpt.body.size(), 8u);
  uint64_t header_len = 0;
  for (int i = 7; i >= 0; --i)
    header_len = (header_len << 8) | static_cast<unsigned char>(ckpt.body[i]);
  const json header = json::parse(ckpt.body.substr(8, header_len), nullptr, false);
  ASSERT_TRUE(header.is_object());
  EXPECT_EQ(header["__metadata__"]["format"], "phri-checkpoint/1");
  EXPECT_EQ(server_->get(job + "/checkpoint", {{"If-None-Match", etag}}).status, 304);
  // The best epoch's checkpoint (here the last epoch's model, so the same tensors; its own name).
  Reply best = server_->get(job + "/checkpoint?checkpoint=best");
  ASSERT_EQ(best.status, 200) << best.body;
  EXPECT_NE(best.header("Content-Disposition").find("-best.safetensors"), std::string::npos);
  EXPECT_EQ(best.body.size(), ckpt.body.size());
  EXPECT_EQ(server_->get(job + "/checkpoint?checkpoint=middle").status, 400);
  EXPECT_NE(
      server_
          ->get("/api/v1/jobs/" + std::to_string(sweep["jobs"][0].get<int64_t>()) + "/checkpoint")
          .header("ETag"),
      etag);

  Reply sep = server_->get(base + "/separability");
  ASSERT_EQ(sep.status, 200) << sep.body;
  const json sc = sep.parsed()["conditions"];
  ASSERT_EQ(sc.size(), 2u);
  EXPECT_EQ(sc[1]["condition"], "+D+A+C");
  EXPECT_EQ(sc[1]["n"], 2);
  EXPECT_TRUE(sc[1]["silhouette"]["mean"].is_number()) << sep.body;
  for (const char* factor : {"motion", "arm", "speed"}) {
    const double acc = sc[1]["knn_accuracy"][factor]["mean"].get<double>();
    EXPECT_GE(acc, 0.0);
    EXPECT_LE(acc, 1.0);
  }
  // Per trajectory: each of the 8 test trajectories votes by its points' majority; the two
  // jobs' 16 votes pooled with a Wilson interval, and each job's own.
  for (const char* factor : {"motion", "arm", "speed"}) {
    const json t = sc[1]["knn_trajectory_accuracy"][factor];
    EXPECT_EQ(t["trajectories"], 16) << sep.body;
    EXPECT_EQ(t["n"], 2);
    const double acc = t["accuracy"].get<double>();
    EXPECT_DOUBLE_EQ(acc, t["correct"].get<double>() / 16);
    EXPECT_LE(t["low"].get<double>(), acc);
    EXPECT_GE(t["high"].get<double>(), acc);
    EXPECT_TRUE(t["mean"].is_number());
  }
  ASSERT_EQ(sc[1]["jobs"].size(), 2u);
  const json job_sep = sc[1]["jobs"][0];
  EXPECT_TRUE(job_sep["job_id"].is_number_integer());
  EXPECT_TRUE(job_sep["silhouette"].is_number());
  EXPECT_EQ(job_sep["knn"]["motion"]["trajectories"], 8);
  EXPECT_TRUE(job_sep["knn"]["motion"]["point_accuracy"].is_number());
  EXPECT_LE(job_sep["knn"]["motion"]["low"].get<double>(),
            job_sep["knn"]["motion"]["accuracy"].get<double>());

  // Throughput was counted.
  const std::string prom = server_->get("/metrics").body;
  EXPECT_NE(prom.find("phri_jobs{state=\"succeeded\"} 4"), std::string::npos) << prom;
  EXPECT_EQ(prom.find("phri_training_sample_steps_total 0\n"), std::string::npos);

  // A record from before the per-trajectory vote (a plain accuracy per factor) is scored
  // again on the next request, to the same numbers.
  ASSERT_EQ(server_->terminate(), 0);
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open((dir_.path() / "data" / "phri.db").c_str(), &db), SQLITE_OK);
    const std::string sql =
        "UPDATE separability SET silhouette = 0.5, knn = "
        "'{\"motion\": 0.5, \"arm\": 0.5, \"speed\": 0.5}' WHERE job_id = " +
        std::to_string(sweep["jobs"][3].get<int64_t>());
    EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK);
    EXPECT_EQ(sqlite3_changes(db), 1);
    // And a job recorded before best epochs were kept: no best epoch, left out of the best table.
    const std::string before =
        "UPDATE test_results SET best_epoch = NULL, best_obs_mse = NULL, best_action_mse = NULL, "
        "best_policy_mse = NULL, best_open_loop = NULL WHERE job_id = " +
        std::to_string(sweep["jobs"][3].get<int64_t>());
    EXPECT_EQ(sqlite3_exec(db, before.c_str(), nullptr, nullptr, nullptr), SQLITE_OK);
    EXPECT_EQ(sqlite3_changes(db), 1);
    sqlite3_close(db);
  }
  ASSERT_TRUE(server_->start()) << server_->log();
  Reply rescored = server_->get(base + "/separability");
  ASSERT_EQ(rescored.status, 200);
  EXPECT_EQ(rescored.body, sep.body);
  const json old = server_->get(job).parsed();
  EXPECT_TRUE(old["best_epoch"].is_null());
  EXPECT_TRUE(old["best_test"].is_null());
  EXPECT_EQ(old["test"], j["test"]);
  EXPECT_EQ(server_->get(base + "/table?checkpoint=best").parsed()["rows"][1]["n"], 1);
  EXPECT_EQ(server_->get(base + "/table").parsed()["rows"][1]["n"], 2);
}

TEST_F(ApiTest, IdempotencyKeyReturnsTheSameDataset) {
  const httplib::Headers key = {{"Idempotency-Key", "sim-7"}};
  Reply first = server_->post("/api/v1/datasets", tiny_dataset(30), key);
  ASSERT_EQ(first.status, 201) << first.body;
  EXPECT_EQ(first.header("Idempotent-Replayed"), "");
  Reply again = server_->post("/api/v1/datasets", tiny_dataset(30), key);
  ASSERT_EQ(again.status, 201) << again.body;
  EXPECT_EQ(again.header("Idempotent-Replayed"), "true");
  EXPECT_EQ(again.parsed(), first.parsed());
  EXPECT_EQ(again.header("Location"), first.header("Location"));
  Reply conflict = server_->post("/api/v1/datasets", tiny_dataset(31), key);
  EXPECT_EQ(conflict.status, 409) << conflict.body;
  EXPECT_EQ(conflict.parsed()["error"]["field"], "Idempotency-Key");
  Reply too_long = server_->post("/api/v1/datasets", tiny_dataset(30),
                                 {{"Idempotency-Key", std::string(201, 'k')}});
  EXPECT_EQ(too_long.status, 400);
  EXPECT_EQ(too_long.parsed()["error"]["field"], "Idempotency-Key");
  EXPECT_EQ(server_->get("/api/v1/datasets").parsed()["total"], 1);
  // The key outlives the process.
  ASSERT_EQ(server_->terminate(), 0);
  ASSERT_TRUE(server_->start()) << server_->log();
  Reply later = server_->post("/api/v1/datasets", tiny_dataset(30), key);
  EXPECT_EQ(later.status, 201);
  EXPECT_EQ(later.parsed()["id"], first.parsed()["id"]);
  Reply fresh = server_->post("/api/v1/datasets", tiny_dataset(30));  // no key: a new dataset
  EXPECT_NE(fresh.parsed()["id"], first.parsed()["id"]);
  EXPECT_EQ(server_->get("/api/v1/datasets").parsed()["total"], 2);
}

TEST_F(ApiTest, IdempotencyKeyReturnsTheSameImport) {
  const std::string body =
      tar_gz({{"manifest.json", manifest()}, {"a.csv", csv(5, 1.0)}, {"b.csv", csv(4, -2.0)}});
  const httplib::Headers key = {{"Idempotency-Key", "upload-1"}};
  const auto import = [&](const std::string& query, const std::string& bytes) {
    return server_->request("POST", "/api/v1/datasets/import" + query, bytes, "application/gzip",
                            key);
  };
  Reply first = import("?name=one", body);
  ASSERT_EQ(first.status, 201) << first.body;
  Reply again = import("?name=one", body);
  ASSERT_EQ(again.status, 201) << again.body;
  EXPECT_EQ(again.header("Idempotent-Replayed"), "true");
  EXPECT_EQ(again.parsed(), first.parsed());
  // Other bytes, or the same bytes under another name, with that key.
  const std::string other =
      tar_gz({{"manifest.json", manifest()}, {"a.csv", csv(5, 2.0)}, {"b.csv", csv(4, -2.0)}});
  EXPECT_EQ(import("?name=one", other).status, 409);
  Reply renamed = import("?name=two", body);
  EXPECT_EQ(renamed.status, 409);
  EXPECT_EQ(renamed.parsed()["error"]["field"], "Idempotency-Key");
  EXPECT_EQ(server_->get("/api/v1/datasets").parsed()["total"], 1);
  // Nothing of the refused uploads is left behind.
  EXPECT_TRUE(fs::is_empty(dir_.path() / "data" / "tmp"));
}

TEST_F(ApiTest, IdempotencyKeyReturnsTheSameSweep) {
  const int64_t ds = tiny();
  const json body = {{"dataset_id", ds},
                     {"preset", "smoke"},
                     {"conditions", {"+D+A+C"}},
                     {"num_seeds", 1},
                     {"config", {{"epochs", 1}}}};
  Reply first = server_->post("/api/v1/sweeps", body, {{"Idempotency-Key", "abc-123"}});
  Reply again = server_->post("/api/v1/sweeps", body, {{"Idempotency-Key", "abc-123"}});
  ASSERT_EQ(first.status, 201) << first.body;
  ASSERT_EQ(again.status, 201) << again.body;
  EXPECT_EQ(again.parsed()["id"], first.parsed()["id"]);
  EXPECT_EQ(again.parsed()["jobs"], first.parsed()["jobs"]);
  EXPECT_EQ(again.header("Idempotent-Replayed"), "true");
  json other = body;
  other["num_seeds"] = 2;
  Reply conflict = server_->post("/api/v1/sweeps", other, {{"Idempotency-Key", "abc-123"}});
  EXPECT_EQ(conflict.status, 409);
  EXPECT_EQ(conflict.parsed()["error"]["field"], "Idempotency-Key");
  Reply fresh = server_->post("/api/v1/sweeps", body);  // no key: a new sweep
  EXPECT_NE(fresh.parsed()["id"], first.parsed()["id"]);
  EXPECT_EQ(server_->get("/api/v1/sweeps").parsed()["total"], 2);

  // Defaults: every condition, the preset's seed count, and the list's filters and paging.
  Reply defaults = server_->post("/api/v1/sweeps", {{"dataset_id", ds}, {"preset", "smoke"}});
  ASSERT_EQ(defaults.status, 201);
  EXPECT_EQ(defaults.parsed()["conditions"].size(), 8u);
  EXPECT_EQ(defaults.parsed()["jobs"].size(), 8u);
  Reply page = server_->get("/api/v1/sweeps?limit=1&offset=1");
  EXPECT_EQ(page.parsed()["total"], 3);
  ASSERT_EQ(page.parsed()["items"].size(), 1u);
  EXPECT_EQ(page.parsed()["items"][0]["id"], fresh.parsed()["id"]);
  ASSERT_TRUE(server_->wait_for(
      "/api/v1/sweeps?state=succeeded", [](const json& l) { return l["total"] == 3; }, 120));
  EXPECT_EQ(server_->get("/api/v1/sweeps?state=queued").parsed()["total"], 0);
}

// GET /api/v1/config/keys is the engine's key table; the OpenAPI config object is built from it.
TEST_F(ApiTest, ConfigKeysAreTheEnginesTable) {
  Reply r = server_->get("/api/v1/config/keys");
  ASSERT_EQ(r.status, 200) << r.body;
  const json body = r.parsed();
  const std::vector<ConfigKeyInfo> keys = config_keys();
  ASSERT_EQ(body["total"], keys.size());
  ASSERT_EQ(body["items"].size(), keys.size());
  for (size_t i = 0; i < keys.size(); ++i) EXPECT_EQ(body["items"][i], to_json(keys[i]));
  json radius;
  for (const json& key : body["items"]) {
    if (key["name"] == "rc_radius") radius = key;
  }
  EXPECT_EQ(radius["default"], 0.9);
  EXPECT_EQ(radius["range"], "(0, 2)");
  EXPECT_EQ(radius["exclusive_maximum"], true);
  EXPECT_EQ(server_->get("/api/v1/config/keys?x=1").status, 400);

  const json doc = server_->get("/api/v1/openapi.json").parsed();
  const json config = doc["components"]["schemas"]["Config"]["properties"];
  ASSERT_EQ(config.size(), keys.size());
  EXPECT_EQ(config["state_dim"]["maximum"], 32);
  EXPECT_EQ(config["optimizer"]["enum"], json({"td-amsgrad", "adam"}));
  EXPECT_TRUE(doc["paths"]["/api/v1/config/keys"].contains("get"));
}

}  // namespace
}  // namespace phri::testing
