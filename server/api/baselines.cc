// GET /api/v1/datasets/{id}/baselines: what a trivial answer scores on the dataset
// (phri/baselines.h), computed once per state_dim and kept with the dataset.
#include <nlohmann/json.hpp>

#include "api/api.h"
#include "api/request_fields.h"
#include "http/reply.h"

namespace phri::server {

void Api::dataset_baselines(const httplib::Request& req, httplib::Response& res, const Params& p) {
  int64_t id = 0;
  int64_t state_dim = 3;
  if (Refusal r = check_query(req, {"state_dim"})) return write_error(res, *r);
  if (Refusal r = path_id(p[0], "dataset", &id)) return write_error(res, *r);
  if (Refusal r =
          query_integer(req, "state_dim", 3, 1, DatasetLibrary::kMaxBaselineStateDim, &state_dim)) {
    return write_error(res, *r);
  }
  Result<nlohmann::json> baselines = datasets_.baselines(id, static_cast<int>(state_dim));
  if (!baselines.ok()) return write_error(res, ApiError::from(baselines.status()));
  write_json(res, 200, *baselines);
}

}  // namespace phri::server
