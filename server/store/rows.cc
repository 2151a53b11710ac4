#include "store/rows.h"

#include <cmath>
#include <nlohmann/json.hpp>

namespace phri::server::sql {

using nlohmann::json;

const char* const kJobSelect = R"SQL(
SELECT j.id, j.sweep_id, w.dataset_id, j.condition, j.seed, j.state, j.progress, j.epoch,
  j.error, j.attempts, w.config, j.created_at, j.started_at, j.finished_at, j.checkpoint_etag,
  t.obs_mse, t.action_mse, t.policy_mse, t.job_id, t.open_loop, j.name, j.notes, j.tags, j.grid,
  t.best_epoch, t.best_obs_mse, t.best_action_mse, t.best_policy_mse, t.best_open_loop,
  p.version, p.git_commit, p.executor, p.host, p.threads, p.cpu_seconds, p.peak_rss_mb,
  p.train_wall_seconds
FROM jobs j JOIN sweeps w ON w.id = j.sweep_id LEFT JOIN test_results t ON t.job_id = j.id
  LEFT JOIN job_provenance p ON p.job_id = j.id
)SQL";

namespace {

// The first of kJobSelect's job_provenance columns.
constexpr int kProvenanceColumn = 29;

// The provenance in kJobSelect's columns from kProvenanceColumn on; nullopt without a row.
std::optional<JobProvenance> provenance_row(const Stmt& st) {
  const int c = kProvenanceColumn;
  if (st.is_null(c)) return std::nullopt;
  JobProvenance p;
  p.version = st.text(c);
  p.commit = st.text(c + 1);
  p.executor = st.text(c + 2);
  p.host = st.text(c + 3);
  p.threads = st.i32(c + 4);
  p.cpu_seconds = st.f64(c + 5);
  p.peak_rss_mb = st.f64(c + 6);
  p.train_wall_seconds = st.f64(c + 7);
  return p;
}

}  // namespace

SplitMetrics split_metrics(double obs, double action, double policy) {
  SplitMetrics m;
  m.obs_mse = obs;
  m.action_mse = action;
  m.policy_mse = policy;
  return m;
}

std::string open_loop_text(const SplitMetrics& m) {
  const json j = to_json(m);
  return json{{"rollout_obs_mse", j["rollout_obs_mse"]},
              {"dyn_rollout_obs_mse", j["dyn_rollout_obs_mse"]}}
      .dump();
}

void read_open_loop(const Stmt& st, int column, SplitMetrics& m) {
  if (st.is_null(column)) return;
  json j = json::parse(st.text(column), nullptr, false);
  if (!j.is_object()) return;
  j["obs_mse"] = m.obs_mse;
  j["action_mse"] = m.action_mse;
  j["policy_mse"] = m.policy_mse;
  Result<SplitMetrics> parsed = split_metrics_from_json(j);
  if (parsed.ok()) m = std::move(*parsed);
}

Result<JobRecord> job_row(const Stmt& st) {
  JobRecord j;
  j.id = st.i64(0);
  j.sweep_id = st.i64(1);
  j.dataset_id = st.i64(2);
  j.condition = st.text(3);
  j.seed = static_cast<uint64_t>(st.i64(4));
  const std::optional<JobState> state = parse_job_state(st.text(5));
  if (!state) return Status::Internal("database: job " + std::to_string(j.id) + " bad state");
  j.state = *state;
  j.progress = st.f64(6);
  j.epoch = st.i32(7);
  j.error = st.text(8);
  j.attempts = st.i32(9);
  Result<json> config = parse_json(st.text(10));
  if (!config.ok()) return config.status();
  j.config = *config;
  j.name = st.text(20);
  j.notes = st.text(21);
  Result<json> tags = parse_json(st.text(22));
  if (tags.ok() && tags->is_array()) {
    for (const json& t : *tags) {
      if (t.is_string()) j.tags.push_back(t.get<std::string>());
    }
  }
  Result<json> grid = parse_json(st.text(23));
  if (grid.ok() && grid->is_object()) j.grid = *grid;
  if (j.config.is_object()) j.config.update(j.grid);  // the grid point over the sweep's config
  j.created_at = st.f64(11);
  j.started_at = st.opt_f64(12);
  j.finished_at = st.opt_f64(13);
  j.checkpoint_etag = st.text(14);
  if (!st.is_null(18)) {
    j.test = split_metrics(st.metric(15), st.metric(16), st.metric(17));
    read_open_loop(st, 19, *j.test);
  }
  if (!st.is_null(24)) {
    j.best_epoch = st.i32(24);
    j.best_test = split_metrics(st.metric(25), st.metric(26), st.metric(27));
    read_open_loop(st, 28, *j.best_test);
  }
  j.provenance = provenance_row(st);
  return j;
}

// Every row a job query gives.
Result<std::vector<JobRecord>> job_rows(Stmt& st) {
  std::vector<JobRecord> out;
  int rc;
  while ((rc = st.step()) == SQLITE_ROW) {
    Result<JobRecord> j = job_row(st);
    if (!j.ok()) return j.status();
    out.push_back(std::move(*j));
  }
  if (rc != SQLITE_DONE) return st.error();
  return out;
}

Status insert_epoch(sqlite3* db, int64_t job_id, const EpochRecord& e) {
  Stmt st(db,
          "INSERT OR REPLACE INTO epochs(job_id, epoch, loss, val_obs_mse, val_action_mse, "
          "val_policy_mse, seconds, val_open_loop, val_loss) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)");
  st.bind(1, job_id)
      .bind(2, e.epoch)
      .bind(3, e.loss)
      .bind(4, e.val.obs_mse)
      .bind(5, e.val.action_mse)
      .bind(6, e.val.policy_mse)
      .bind(7, e.seconds)
      .bind(8, open_loop_text(e.val))
      .bind(9, e.val_loss);
  return st.run();
}

Status delete_results(sqlite3* db, int64_t job_id) {
  for (const char* sql :
       {"DELETE FROM epochs WHERE job_id = ?", "DELETE FROM latents WHERE job_id = ?",
        "DELETE FROM test_results WHERE job_id = ?", "DELETE FROM separability WHERE job_id = ?",
        "DELETE FROM job_provenance WHERE job_id = ?"}) {
    Stmt st(db, sql);
    Status s = st.bind(1, job_id).run();
    if (!s.ok()) return s;
  }
  return Status::Ok();
}

Status update_annotation(sqlite3* db, const char* table, const char* noun, int64_t id,
                         const std::optional<std::string>& name,
                         const std::optional<std::string>& notes,
                         const std::optional<std::vector<std::string>>& tags) {
  const std::string text = std::string("UPDATE ") + table +
                           " SET name = IFNULL(?2, name), notes = IFNULL(?3, notes), "
                           "tags = IFNULL(?4, tags) WHERE id = ?1";
  Stmt st(db, text.c_str());
  if (!st.prepared()) return st.error();
  std::optional<std::string> tag_text;
  if (tags) tag_text = nlohmann::json(*tags).dump();
  Status s = st.bind(1, id)
                 .bind_optional(2, name)
                 .bind_optional(3, notes)
                 .bind_optional(4, tag_text)
                 .run();
  if (!s.ok()) return s;
  if (sqlite3_changes(db) == 0) {
    return Status::NotFound(std::string("no ") + noun + " " + std::to_string(id)).with_field("id");
  }
  return Status::Ok();
}

Status insert_separability(sqlite3* db, int64_t job_id, const LatentSeparability& s) {
  Stmt st(db, "INSERT OR REPLACE INTO separability(job_id, silhouette, knn) VALUES (?, ?, ?)");
  return st.bind(1, job_id).bind_optional(2, s.silhouette).bind(3, knn_to_json(s.knn).dump()).run();
}

}  // namespace phri::server::sql
