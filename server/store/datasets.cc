// Store: the datasets table and its idempotency keys.
#include "store/store.h"

#include <utility>

#include "store/sqlite.h"

namespace phri::server {

using nlohmann::json;
using sql::not_found;
using sql::parse_json;
using sql::Stmt;
using sql::Transaction;

namespace {

constexpr const char* kDatasetColumns =
    "id, name, source, params, dt, obs_dim, act_dim, trajectories, splits, created_at";

Result<DatasetRecord> dataset_row(const Stmt& st) {
  DatasetRecord d;
  d.id = st.i64(0);
  d.name = st.text(1);
  d.source = st.text(2);
  Result<json> params = parse_json(st.text(3));
  if (!params.ok()) return params.status();
  d.params = *params;
  d.dt = st.f64(4);
  d.obs_dim = st.i32(5);
  d.act_dim = st.i32(6);
  d.trajectories = st.i32(7);
  Result<json> splits = parse_json(st.text(8));
  if (!splits.ok()) return splits.status();
  d.splits = *splits;
  d.created_at = st.f64(9);
  return d;
}

Status key_in_use(const std::string& message) {
  return Status::FailedPrecondition(message).with_field("Idempotency-Key");
}

// The request hash and dataset id recorded for key, or nullopt.
Result<std::optional<std::pair<std::string, int64_t>>> find_dataset_key(sqlite3* db,
                                                                        const std::string& key) {
  Stmt st(db, "SELECT request_hash, dataset_id FROM dataset_idempotency_keys WHERE key = ?");
  if (!st.prepared()) return st.error();
  st.bind(1, key);
  const int rc = st.step();
  if (rc == SQLITE_DONE) return std::optional<std::pair<std::string, int64_t>>();
  if (rc != SQLITE_ROW) return st.error();
  return std::optional<std::pair<std::string, int64_t>>(std::make_pair(st.text(0), st.i64(1)));
}

}  // namespace

Result<std::optional<int64_t>> Store::dataset_for_key(const IdempotencyKey& key) {
  auto r = reader();
  if (!r.ok()) return r.status();
  Result<std::optional<std::pair<std::string, int64_t>>> found =
      find_dataset_key((*r)->db(), key.key);
  if (!found.ok()) return found.status();
  if (!found->has_value()) return std::optional<int64_t>();
  if ((*found)->first != key.request_hash) {
    return key_in_use("this Idempotency-Key was used before with a different request");
  }
  return std::optional<int64_t>((*found)->second);
}

Result<int64_t> Store::insert_dataset(const DatasetRecord& d,
                                      const std::function<Status(int64_t)>& place,
                                      const IdempotencyKey& key) {
  std::lock_guard<std::mutex> lock(write_mu_);
  Transaction tx(writer_);
  if (!tx.status().ok()) return tx.status();
  if (!key.key.empty()) {
    Result<std::optional<std::pair<std::string, int64_t>>> found =
        find_dataset_key(writer_, key.key);
    if (!found.ok()) return found.status();
    if (found->has_value()) {
      return key_in_use(
          "a request with this Idempotency-Key was made at the same time; send this one again "
          "for that request's answer");
    }
  }
  Stmt st(writer_,
          "INSERT INTO datasets(name, source, params, dt, obs_dim, act_dim, trajectories, "
          "splits, created_at) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)");
  st.bind(1, d.name)
      .bind(2, d.source)
      .bind(3, d.params.dump())
      .bind(4, d.dt)
      .bind(5, d.obs_dim)
      .bind(6, d.act_dim)
      .bind(7, d.trajectories)
      .bind(8, d.splits.dump())
      .bind(9, d.created_at);
  Status s = st.run();
  if (!s.ok()) return s;
  const int64_t id = sqlite3_last_insert_rowid(writer_);
  if (!key.key.empty()) {
    Stmt k(writer_,
           "INSERT INTO dataset_idempotency_keys(key, request_hash, dataset_id, created_at) "
           "VALUES (?, ?, ?, ?)");
    s = k.bind(1, key.key).bind(2, key.request_hash).bind(3, id).bind(4, d.created_at).run();
    if (!s.ok()) return s;
  }
  if (place) {
    s = place(id);
    if (!s.ok()) return s;
  }
  s = tx.commit();
  if (!s.ok()) return s;
  return id;
}

Result<DatasetRecord> Store::dataset(int64_t id) {
  auto r = reader();
  if (!r.ok()) return r.status();
  const std::string sql = std::string("SELECT ") + kDatasetColumns + " FROM datasets WHERE id = ?";
  Stmt st((*r)->db(), sql.c_str());
  if (!st.prepared()) return st.error();
  st.bind(1, id);
  const int rc = st.step();
  if (rc == SQLITE_DONE) return not_found("dataset", id);
  if (rc != SQLITE_ROW) return st.error();
  return dataset_row(st);
}

Result<Listing<DatasetRecord>> Store::datasets(const Page& page) {
  auto r = reader();
  if (!r.ok()) return r.status();
  Listing<DatasetRecord> out;
  {
    Stmt st((*r)->db(), "SELECT COUNT(*) FROM datasets");
    if (st.step() != SQLITE_ROW) return st.error();
    out.total = st.i64(0);
  }
  const std::string sql =
      std::string("SELECT ") + kDatasetColumns + " FROM datasets ORDER BY id LIMIT ? OFFSET ?";
  Stmt st((*r)->db(), sql.c_str());
  if (!st.prepared()) return st.error();
  st.bind(1, page.limit).bind(2, page.offset);
  int rc;
  while ((rc = st.step()) == SQLITE_ROW) {
    Result<DatasetRecord> d = dataset_row(st);
    if (!d.ok()) return d.status();
    out.items.push_back(std::move(*d));
  }
  if (rc != SQLITE_DONE) return st.error();
  return out;
}

Status Store::delete_dataset(int64_t id) {
  std::lock_guard<std::mutex> lock(write_mu_);
  Transaction tx(writer_);
  if (!tx.status().ok()) return tx.status();
  {
    Stmt st(writer_, "SELECT COUNT(*) FROM datasets WHERE id = ?");
    st.bind(1, id);
    if (st.step() != SQLITE_ROW) return st.error();
    if (st.i64(0) == 0) return not_found("dataset", id);
  }
  std::vector<int64_t> sweeps;
  {
    Stmt st(writer_, "SELECT id FROM sweeps WHERE dataset_id = ? ORDER BY id");
    st.bind(1, id);
    int rc;
    while ((rc = st.step()) == SQLITE_ROW) sweeps.push_back(st.i64(0));
    if (rc != SQLITE_DONE) return st.error();
  }
  if (!sweeps.empty()) {
    std::string list;
    for (size_t i = 0; i < sweeps.size() && i < 5; ++i)
      list += (i ? ", " : "") + std::to_string(sweeps[i]);
    if (sweeps.size() > 5) list += ", …";
    return Status::FailedPrecondition(
               "dataset " + std::to_string(id) + " is used by " + std::to_string(sweeps.size()) +
               (sweeps.size() == 1 ? " sweep (" : " sweeps (") + list + "): delete them first")
        .with_field("id");
  }
  for (const char* sql : {"DELETE FROM dataset_idempotency_keys WHERE dataset_id = ?1",
                          "DELETE FROM datasets WHERE id = ?1"}) {
    Stmt st(writer_, sql);
    Status s = st.bind(1, id).run();
    if (!s.ok()) return s;
  }
  return tx.commit();
}

}  // namespace phri::server
