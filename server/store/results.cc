// Store: a job's results: epochs, latents and separability.
#include "store/store.h"

#include <cstring>

#include "store/rows.h"
#include "store/sqlite.h"

namespace phri::server {

using nlohmann::json;
using sql::insert_separability;
using sql::parse_json;
using sql::read_open_loop;
using sql::split_metrics;
using sql::Stmt;

Result<std::vector<EpochRecord>> Store::epochs(int64_t job_id) {
  auto r = reader();
  if (!r.ok()) return r.status();
  Stmt st((*r)->db(),
          "SELECT epoch, loss, val_obs_mse, val_action_mse, val_policy_mse, seconds, "
          "val_open_loop, val_loss FROM epochs WHERE job_id = ? ORDER BY epoch");
  if (!st.prepared()) return st.error();
  st.bind(1, job_id);
  std::vector<EpochRecord> out;
  int rc;
  while ((rc = st.step()) == SQLITE_ROW) {
    EpochRecord e;
    e.epoch = st.i32(0);
    e.loss = st.metric(1);
    e.val = split_metrics(st.metric(2), st.metric(3), st.metric(4));
    read_open_loop(st, 6, e.val);
    e.seconds = st.f64(5);
    e.val_loss = st.metric(7);
    out.push_back(e);
  }
  if (rc != SQLITE_DONE) return st.error();
  return out;
}

Result<std::vector<LatentTrajectory>> Store::latents(int64_t job_id,
                                                     const std::optional<std::string>& split) {
  auto r = reader();
  if (!r.ok()) return r.status();
  Stmt st((*r)->db(),
          "SELECT trajectory, split, labels, steps, state_dim, states FROM latents "
          "WHERE job_id = ?1 AND (?2 IS NULL OR split = ?2) ORDER BY trajectory");
  if (!st.prepared()) return st.error();
  st.bind(1, job_id).bind_optional(2, split);
  std::vector<LatentTrajectory> out;
  int rc;
  while ((rc = st.step()) == SQLITE_ROW) {
    LatentTrajectory l;
    l.trajectory = st.i32(0);
    l.split = st.text(1);
    Result<json> labels = parse_json(st.text(2));
    if (!labels.ok()) return labels.status();
    for (auto it = labels->begin(); it != labels->end(); ++it) {
      if (it.value().is_string()) l.labels[it.key()] = it.value().get<std::string>();
    }
    const int64_t steps = st.i64(3);
    const int64_t dim = st.i64(4);
    const std::string bytes = st.blob(5);
    if (static_cast<int64_t>(bytes.size()) != steps * dim * static_cast<int64_t>(sizeof(float))) {
      return Status::Internal("database: latent of job " + std::to_string(job_id) +
                              " has the wrong size");
    }
    l.states.resize(steps, dim);
    if (!bytes.empty()) std::memcpy(l.states.data(), bytes.data(), bytes.size());
    out.push_back(std::move(l));
  }
  if (rc != SQLITE_DONE) return st.error();
  return out;
}

Status Store::record_separability(int64_t job_id, const LatentSeparability& separability) {
  std::lock_guard<std::mutex> lock(write_mu_);
  return insert_separability(writer_, job_id, separability);
}

Result<std::map<int64_t, LatentSeparability>> Store::sweep_separability(int64_t sweep_id) {
  auto r = reader();
  if (!r.ok()) return r.status();
  Stmt st((*r)->db(),
          "SELECT s.job_id, s.silhouette, s.knn FROM separability s JOIN jobs j ON j.id = s.job_id "
          "WHERE j.sweep_id = ? ORDER BY s.job_id");
  if (!st.prepared()) return st.error();
  st.bind(1, sweep_id);
  std::map<int64_t, LatentSeparability> out;
  int rc;
  while ((rc = st.step()) == SQLITE_ROW) {
    LatentSeparability s;
    s.silhouette = st.opt_f64(1);
    Result<json> knn = parse_json(st.text(2));
    if (!knn.ok()) return knn.status();
    s.knn = knn_from_json(*knn, &s.current);
    out[st.i64(0)] = std::move(s);
  }
  if (rc != SQLITE_DONE) return st.error();
  return out;
}

}  // namespace phri::server
