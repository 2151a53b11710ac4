// GET /api/v1/config/keys: the engine's config key table (docs/model.md#config-keys-and-presets).
#include "api/api.h"
#include "api/request_fields.h"
#include "http/reply.h"
#include "phri/train_config.h"

namespace phri::server {

void Api::config_keys(const httplib::Request& req, httplib::Response& res, const Params&) {
  if (Refusal r = check_query(req, {})) return write_error(res, *r);
  nlohmann::json items = nlohmann::json::array();
  for (const ConfigKeyInfo& key : phri::config_keys()) items.push_back(to_json(key));
  write_json(res, 200, {{"items", items}, {"total", items.size()}});
}

}  // namespace phri::server
