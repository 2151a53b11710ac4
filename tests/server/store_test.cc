// The SQLite store: migrations (in order, recorded, upgrade in place), datasets, sweeps with
// idempotency, the job lifecycle and results.
#include "store/store.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <tuple>

namespace phri::server {
namespace {

namespace fs = std::filesystem;

class StoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("phri-store-test-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    Result<std::vector<Migration>> m = load_migrations(PHRI_SOURCE_DIR "/migrations");
    ASSERT_TRUE(m.ok()) << m.status().message();
    migrations_ = *m;
    ASSERT_GE(migrations_.size(), 2u);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::unique_ptr<Store> open_store(const std::vector<Migration>& migrations) {
    Result<std::unique_ptr<Store>> s = Store::open((dir_ / "phri.db").string(), migrations);
    EXPECT_TRUE(s.ok()) << s.status().message();
    return s.ok() ? std::move(*s) : nullptr;
  }

  int64_t add_dataset(Store& store) {
    DatasetRecord d;
    d.name = "rope";
    d.source = "simulator";
    d.dt = 1.0 / 30;
    d.obs_dim = 60;
    d.act_dim = 3;
    d.trajectories = 24;
    d.splits = {{"train", 8}, {"val", 8}, {"test", 8}};
    d.created_at = 1.0;
    Result<int64_t> id = store.insert_dataset(d, nullptr);
    EXPECT_TRUE(id.ok()) << id.status().message();
    return id.ok() ? *id : 0;
  }

  NewSweep new_sweep(int64_t dataset_id, int conditions, int seeds) {
    NewSweep n;
    n.name = "ablation";
    n.dataset_id = dataset_id;
    n.preset = "smoke";
    n.config = {{"epochs", 2}};
    n.overrides = nlohmann::json::object();
    const char* all[] = {"-D-A-C", "-D-A+C", "-D+A-C", "-D+A+C",
                         "+D-A-C", "+D-A+C", "+D+A-C", "+D+A+C"};
    for (int i = 0; i < conditions; ++i) n.conditions.push_back(all[i]);
    for (int s = 0; s < seeds; ++s) n.seeds.push_back(static_cast<uint64_t>(s));
    n.created_at = 2.0;
    return n;
  }

  fs::path dir_;
  std::vector<Migration> migrations_;
};

TEST_F(StoreTest, AppliesMigrationsInOrderAndRecordsThem) {
  auto store = open_store(migrations_);
  ASSERT_TRUE(store);
  Result<std::vector<int>> versions = store->schema_versions();
  ASSERT_TRUE(versions.ok());
  ASSERT_EQ(versions->size(), migrations_.size());
  for (size_t i = 0; i < migrations_.size(); ++i) EXPECT_EQ((*versions)[i], migrations_[i].version);
  store.reset();
  // Opening again applies nothing new and keeps the records.
  store = open_store(migrations_);
  ASSERT_TRUE(store);
  EXPECT_EQ(store->schema_versions()->size(), migrations_.size());
}

TEST_F(StoreTest, OldDataFolderUpgradesInPlace) {
  std::vector<Migration> first(migrations_.begin(), migrations_.begin() + 1);
  int64_t dataset_id = 0;
  {
    auto old_store = open_store(first);
    ASSERT_TRUE(old_store);
    ASSERT_EQ(*old_store->schema_versions(), std::vector<int>{first[0].version});
    dataset_id = add_dataset(*old_store);
  }
  auto store = open_store(migrations_);
  ASSERT_TRUE(store);
  EXPECT_EQ(store->schema_versions()->size(), migrations_.size());
  Result<DatasetRecord> d = store->dataset(dataset_id);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->name, "rope");
  // The upgraded schema works: idempotency keys are a later migration.
  NewSweep n = new_sweep(dataset_id, 1, 1);
  n.idempotency_key = "k";
  n.request_hash = "h";
  EXPECT_TRUE(store->create_sweep(n).ok());
}

TEST_F(StoreTest, RefusesADatabaseOfANewerSchema) {
  { ASSERT_TRUE(open_store(migrations_)); }
  std::vector<Migration> fewer(migrations_.begin(), migrations_.begin() + 1);
  Result<std::unique_ptr<Store>> s = Store::open((dir_ / "phri.db").string(), fewer);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), Status::Code::kFailedPrecondition);
}

TEST_F(StoreTest, LoadMigrationsRefusesDuplicateVersions) {
  const fs::path m = dir_ / "m";
  fs::create_directories(m);
  std::ofstream(m / "0001_a.sql") << "CREATE TABLE a (x);";
  std::ofstream(m / "0001_b.sql") << "CREATE TABLE b (x);";
  EXPECT_FALSE(load_migrations(m.string()).ok());
  EXPECT_FALSE(load_migrations((dir_ / "missing").string()).ok());
}

TEST_F(StoreTest, DatasetRowRollsBackWhenItsFilesFail) {
  auto store = open_store(migrations_);
  DatasetRecord d;
  d.name = "x";
  d.source = "import";
  d.splits = {{"train", 1}};
  Result<int64_t> id =
      store->insert_dataset(d, [](int64_t) { return Status::IoError("disk full"); });
  EXPECT_FALSE(id.ok());
  EXPECT_EQ(store->datasets(Page{})->total, 0);
  const int64_t good = add_dataset(*store);
  EXPECT_EQ(store->datasets(Page{})->total, 1);
  EXPECT_EQ(store->dataset(good)->trajectories, 24);
  Result<DatasetRecord> missing = store->dataset(good + 100);
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), Status::Code::kNotFound);
  EXPECT_EQ(missing.status().field(), "id");
}

TEST_F(StoreTest, SweepMakesOneJobPerConditionAndSeed) {
  auto store = open_store(migrations_);
  const int64_t ds = add_dataset(*store);
  Result<CreatedSweep> c = store->create_sweep(new_sweep(ds, 3, 2));
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_EQ(c->jobs.size(), 6u);
  EXPECT_FALSE(c->replayed);
  EXPECT_EQ(c->sweep.state, "queued");
  EXPECT_EQ(c->sweep.counts.queued, 6);
  Result<std::vector<JobRecord>> jobs = store->sweep_jobs(c->sweep.id);
  ASSERT_TRUE(jobs.ok());
  EXPECT_EQ((*jobs)[0].condition, "-D-A-C");
  EXPECT_EQ((*jobs)[0].seed, 0u);
  EXPECT_EQ((*jobs)[1].seed, 1u);
  EXPECT_EQ((*jobs)[2].condition, "-D-A+C");
  EXPECT_EQ((*jobs)[0].config["epochs"], 2);
  EXPECT_EQ((*jobs)[0].dataset_id, ds);

  Result<CreatedSweep> bad = store->create_sweep(new_sweep(ds + 7, 1, 1));
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), Status::Code::kNotFound);
  EXPECT_EQ(bad.status().field(), "dataset_id");
}

TEST_F(StoreTest, IdempotencyKeyReplaysTheSameSweep) {
  auto store = open_store(migrations_);
  const int64_t ds = add_dataset(*store);
  NewSweep n = new_sweep(ds, 2, 1);
  n.idempotency_key = "retry-1";
  n.request_hash = "abc";
  Result<CreatedSweep> first = store->create_sweep(n);
  Result<CreatedSweep> again = store->create_sweep(n);
  ASSERT_TRUE(first.ok() && again.ok());
  EXPECT_TRUE(again->replayed);
  EXPECT_EQ(again->sweep.id, first->sweep.id);
  EXPECT_EQ(again->jobs, first->jobs);
  EXPECT_EQ(store->sweeps(std::nullopt, Page{})->total, 1);
  n.request_hash = "different";
  Result<CreatedSweep> conflict = store->create_sweep(n);
  ASSERT_FALSE(conflict.ok());
  EXPECT_EQ(conflict.status().code(), Status::Code::kFailedPrecondition);
}

TEST_F(StoreTest, DatasetIdempotencyKeyIsRecordedWithTheRow) {
  auto store = open_store(migrations_);
  const IdempotencyKey key{"sim-1", "abc"};
  Result<std::optional<int64_t>> unused = store->dataset_for_key(key);
  ASSERT_TRUE(unused.ok()) << unused.status().message();
  EXPECT_FALSE(unused->has_value());
  DatasetRecord d;
  d.name = "rope";
  d.source = "simulator";
  d.splits = {{"train", 1}, {"val", 1}, {"test", 1}};
  // A failure to place the files rolls back the key with the row.
  Result<int64_t> failed = store->insert_dataset(
      d, [](int64_t) { return Status::IoError("disk full"); }, key);
  ASSERT_FALSE(failed.ok());
  EXPECT_FALSE(store->dataset_for_key(key)->has_value());
  Result<int64_t> id = store->insert_dataset(d, nullptr, key);
  ASSERT_TRUE(id.ok()) << id.status().message();
  EXPECT_EQ(*store->dataset_for_key(key), std::optional<int64_t>(*id));
  // The same key again: by another request (a different hash) or one at the same time.
  Result<std::optional<int64_t>> other = store->dataset_for_key({"sim-1", "different"});
  ASSERT_FALSE(other.ok());
  EXPECT_EQ(other.status().code(), Status::Code::kFailedPrecondition);
  EXPECT_EQ(other.status().field(), "Idempotency-Key");
  Result<int64_t> twice = store->insert_dataset(d, nullptr, key);
  ASSERT_FALSE(twice.ok());
  EXPECT_EQ(twice.status().field(), "Idempotency-Key");
  EXPECT_EQ(store->datasets(Page{})->total, 1);
}

TEST_F(StoreTest, ClaimsFifoBySweepThenJob) {
  auto store = open_store(migrations_);
  const int64_t ds = add_dataset(*store);
  const CreatedSweep a = *store->create_sweep(new_sweep(ds, 2, 1));
  const CreatedSweep b = *store->create_sweep(new_sweep(ds, 1, 1));
  std::vector<int64_t> order;
  for (;;) {
    Result<std::optional<JobRecord>> next = store->claim_next_job(10.0);
    ASSERT_TRUE(next.ok());
    if (!next->has_value()) break;
    EXPECT_EQ((*next)->state, JobState::kRunning);
    EXPECT_EQ((*next)->attempts, 1);
    order.push_back((*next)->id);
  }
  EXPECT_EQ(order, (std::vector<int64_t>{a.jobs[0], a.jobs[1], b.jobs[0]}));
  EXPECT_EQ(store->sweep(a.sweep.id)->state, "running");
  // A restart puts them all back, in the same order.
  EXPECT_EQ(*store->requeue_running(), 3);
  EXPECT_EQ((*store->claim_next_job(11.0))->id, a.jobs[0]);
}

TEST_F(StoreTest, JobLifecycleAndResults) {
  auto store = open_store(migrations_);
  const int64_t ds = add_dataset(*store);
  const CreatedSweep c = *store->create_sweep(new_sweep(ds, 1, 3));
  const int64_t job = (*store->claim_next_job(5.0))->id;

  EpochRecord e1{1, 0.5, {0.1, 0.2, 0.3}, 1.5};
  ASSERT_TRUE(store->record_epoch(job, e1, 0.5).ok());
  EXPECT_EQ(store->job(job)->epoch, 1);
  EXPECT_DOUBLE_EQ(store->job(job)->progress, 0.5);

  TrainOutcome outcome;
  outcome.epochs = {e1, EpochRecord{2, 0.25, {std::nan(""), 0.02, 0.03}, 1.0}};
  outcome.test = {0.7, 0.8, 0.9};
  LatentTrajectory l;
  l.trajectory = 4;
  l.split = "test";
  l.labels = {{"motion", "rotation"}, {"arm", "left"}};
  l.states.resize(2, 3);
  l.states << 1, 2, 3, 4, 5, 6;
  outcome.latents = {l};
  LatentSeparability sep;
  sep.silhouette = 0.25;
  sep.knn = {{"motion", {0.75, 8, 6}}, {"arm", {1.0, 8, 8}}};
  ASSERT_TRUE(store->finish_succeeded(job, outcome, sep, "etag1", 9.0).ok());
  std::map<int64_t, LatentSeparability> seps = *store->sweep_separability(c.sweep.id);
  ASSERT_EQ(seps.size(), 1u);
  EXPECT_DOUBLE_EQ(*seps[job].silhouette, 0.25);
  EXPECT_DOUBLE_EQ(seps[job].knn.at("arm").point_accuracy, 1.0);
  EXPECT_EQ(seps[job].knn.at("motion").trajectories, 8);
  EXPECT_EQ(seps[job].knn.at("motion").correct, 6);
  EXPECT_TRUE(seps[job].current);

  Result<JobRecord> done = store->job(job);
  ASSERT_TRUE(done.ok());
  EXPECT_EQ(done->state, JobState::kSucceeded);
  EXPECT_EQ(done->epoch, 2);
  ASSERT_TRUE(done->test.has_value());
  EXPECT_DOUBLE_EQ(done->test->action_mse, 0.8);
  EXPECT_EQ(done->checkpoint_etag, "etag1");
  std::vector<EpochRecord> epochs = *store->epochs(job);
  ASSERT_EQ(epochs.size(), 2u);
  EXPECT_TRUE(std::isnan(epochs[1].val.obs_mse));  // NaN survives as NULL
  EXPECT_DOUBLE_EQ(epochs[1].val.action_mse, 0.02);
  std::vector<LatentTrajectory> latents = *store->latents(job, std::string("test"));
  ASSERT_EQ(latents.size(), 1u);
  EXPECT_EQ(latents[0].trajectory, 4);
  EXPECT_EQ(latents[0].labels.at("arm"), "left");
  EXPECT_EQ(latents[0].states(1, 2), 6.0f);
  EXPECT_TRUE(store->latents(job, std::string("train"))->empty());

  // Second job fails, third is cancelled while queued; both can be retried, results dropped.
  const int64_t second = (*store->claim_next_job(10.0))->id;
  ASSERT_TRUE(store->record_epoch(second, e1, 0.5).ok());
  ASSERT_TRUE(store->finish_failed(second, "loss became NaN at epoch 1, step 3", 11.0).ok());
  const int64_t third = c.jobs[2];
  EXPECT_TRUE(*store->cancel_if_queued(third, 12.0));
  EXPECT_FALSE(*store->cancel_if_queued(third, 12.0));
  EXPECT_FALSE(*store->cancel_if_queued(job, 12.0));  // succeeded stays succeeded
  SweepRecord sweep = *store->sweep(c.sweep.id);
  EXPECT_EQ(sweep.state, "failed");
  EXPECT_EQ(sweep.counts.succeeded, 1);
  EXPECT_EQ(sweep.counts.failed, 1);
  EXPECT_EQ(sweep.counts.cancelled, 1);
  EXPECT_DOUBLE_EQ(sweep.work_done, 3.0);
  ASSERT_TRUE(sweep.finished_at.has_value());

  EXPECT_FALSE(*store->reset_for_retry(job));
  EXPECT_TRUE(*store->reset_for_retry(second));
  EXPECT_TRUE(*store->reset_for_retry(third));
  Result<JobRecord> again = store->job(second);
  EXPECT_EQ(again->state, JobState::kQueued);
  EXPECT_TRUE(again->error.empty());
  EXPECT_TRUE(store->epochs(second)->empty());
  EXPECT_EQ(store->sweep(c.sweep.id)->state, "running");

  Result<Listing<JobRecord>> queued = store->jobs(c.sweep.id, JobState::kQueued, Page{1, 0});
  EXPECT_EQ(queued->total, 2);
  EXPECT_EQ(queued->items.size(), 1u);
  EXPECT_EQ(store->job_counts()->queued, 2);
}

TEST_F(StoreTest, GridSweepMakesAJobPerConditionPointAndSeedWithItsConfig) {
  auto store = open_store(migrations_);
  ASSERT_NE(store, nullptr);
  const int64_t dataset = add_dataset(*store);
  NewSweep n = new_sweep(dataset, 2, 2);
  n.config = {{"epochs", 2}, {"n_rc", 1000}, {"lr", 0.001}};
  n.grid = {{"n_rc", {20, 40}}};
  n.points = {{{"n_rc", 20}}, {{"n_rc", 40}}};
  Result<CreatedSweep> created = store->create_sweep(n);
  ASSERT_TRUE(created.ok()) << created.status().message();
  EXPECT_EQ(created->sweep.grid, n.grid);
  ASSERT_EQ(created->jobs.size(), 8u);
  Result<std::vector<JobRecord>> jobs = store->sweep_jobs(created->sweep.id);
  ASSERT_TRUE(jobs.ok());
  // Conditions outer, grid points, then seeds.
  const std::vector<std::tuple<std::string, int, uint64_t>> expected = {
      {"-D-A-C", 20, 0}, {"-D-A-C", 20, 1}, {"-D-A-C", 40, 0}, {"-D-A-C", 40, 1},
      {"-D-A+C", 20, 0}, {"-D-A+C", 20, 1}, {"-D-A+C", 40, 0}, {"-D-A+C", 40, 1}};
  for (size_t i = 0; i < expected.size(); ++i) {
    const JobRecord& j = (*jobs)[i];
    EXPECT_EQ(j.condition, std::get<0>(expected[i])) << i;
    EXPECT_EQ(j.grid, (nlohmann::json{{"n_rc", std::get<1>(expected[i])}})) << i;
    EXPECT_EQ(j.seed, std::get<2>(expected[i])) << i;
    // The job's config is the sweep's with its grid point over it.
    EXPECT_EQ(j.config["n_rc"], std::get<1>(expected[i])) << i;
    EXPECT_EQ(j.config["lr"], 0.001) << i;
  }
  EXPECT_EQ(store->job(created->jobs[2])->config["n_rc"], 40);
  // The sweep keeps its own config; a sweep without a grid has {} and jobs with {}.
  EXPECT_EQ(store->sweep(created->sweep.id)->config["n_rc"], 1000);
  Result<CreatedSweep> plain = store->create_sweep(new_sweep(dataset, 1, 1));
  ASSERT_TRUE(plain.ok());
  EXPECT_EQ(plain->sweep.grid, nlohmann::json::object());
  EXPECT_EQ(store->job(plain->jobs[0])->grid, nlohmann::json::object());
}

TEST_F(StoreTest, JobNamesNotesTagsAndTheirListing) {
  auto store = open_store(migrations_);
  ASSERT_NE(store, nullptr);
  Result<CreatedSweep> created = store->create_sweep(new_sweep(add_dataset(*store), 1, 3));
  ASSERT_TRUE(created.ok());
  const std::vector<int64_t>& ids = created->jobs;
  ASSERT_TRUE(
      store->update_job(ids[0], "first", "a note", std::vector<std::string>{"a", "b"}).ok());
  ASSERT_TRUE(
      store->update_job(ids[2], std::nullopt, std::nullopt, std::vector<std::string>{"b"}).ok());
  // Only the fields given change.
  ASSERT_TRUE(store->update_job(ids[0], std::nullopt, "another", std::nullopt).ok());
  Result<JobRecord> first = store->job(ids[0]);
  EXPECT_EQ(first->name, "first");
  EXPECT_EQ(first->notes, "another");
  EXPECT_EQ(first->tags, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(store->update_job(9999, "x", std::nullopt, std::nullopt).code(),
            Status::Code::kNotFound);

  Result<Listing<JobRecord>> tagged = store->jobs(std::nullopt, std::nullopt, Page{}, "b", true);
  ASSERT_TRUE(tagged.ok());
  ASSERT_EQ(tagged->total, 2);
  EXPECT_EQ(tagged->items[0].id, ids[2]);  // newest first
  EXPECT_EQ(tagged->items[1].id, ids[0]);
  EXPECT_EQ(store->jobs(std::nullopt, std::nullopt, Page{}, "a")->total, 1);
  EXPECT_EQ(store->jobs(std::nullopt, std::nullopt, Page{})->items[0].id, ids[0]);
}

TEST_F(StoreTest, DatasetDeleteIsRefusedWhileASweepUsesIt) {
  auto store = open_store(migrations_);
  ASSERT_NE(store, nullptr);
  const int64_t used = add_dataset(*store);
  const int64_t spare = add_dataset(*store);
  Result<CreatedSweep> created = store->create_sweep(new_sweep(used, 1, 1));
  ASSERT_TRUE(created.ok());
  Status refused = store->delete_dataset(used);
  EXPECT_EQ(refused.code(), Status::Code::kFailedPrecondition);
  EXPECT_NE(refused.message().find("used by 1 sweep (" + std::to_string(created->sweep.id) + ")"),
            std::string::npos)
      << refused.message();
  EXPECT_TRUE(store->dataset(used).ok());
  ASSERT_TRUE(store->delete_dataset(spare).ok());
  EXPECT_EQ(store->dataset(spare).status().code(), Status::Code::kNotFound);
  EXPECT_EQ(store->delete_dataset(spare).code(), Status::Code::kNotFound);
  // Once its sweep is gone the dataset can go too.
  ASSERT_TRUE(*store->cancel_if_queued(created->jobs[0], 3.0));
  ASSERT_TRUE(store->delete_sweep(created->sweep.id).ok());
  EXPECT_TRUE(store->delete_dataset(used).ok());
  EXPECT_EQ(store->datasets(Page{})->total, 0);
}

}  // namespace
}  // namespace phri::server
