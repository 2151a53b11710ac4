// The building blocks of the OpenAPI document (GET /api/v1/openapi.json): references, bodies,
// answers, parameters and schema shorthands, and the component schemas of the API's JSON
// shapes. For api/openapi.cc only. Pure functions.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "phri/train_config.h"

namespace phri::server::openapi {

using nlohmann::json;

json ref(const std::string& schema);
json list_of(const std::string& schema);
json json_body(const json& schema);
json answer(const std::string& description, const json& content = nullptr);
json error_answer(const std::string& description);
json path_param(const std::string& name, const std::string& description);
json query_param(const std::string& name, const json& schema, const std::string& description);
// A reservoir knob (a config key) as a query parameter, with the key's default and range.
json knob(const std::string& name, const std::string& description);
// The JSON schema of one config key's value: type, default, bounds or enum, meaning.
json config_key_schema(const phri::ConfigKeyInfo& key);
json idempotency_key(const std::string& description);
json paging();
json state_enum();
json number();
json integer();
json string();
json nullable(json schema);
json object(const json& properties, const json& required = json::array());
json array_of(const json& items);
json stat();

// Every component schema, by name ("Dataset", "Sweep", "Job", "Error", ...).
json schemas();

}  // namespace phri::server::openapi
