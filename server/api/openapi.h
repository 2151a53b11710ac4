// The OpenAPI 3 description of the API (GET /api/v1/openapi.json): every route of
// Api::routes() with its parameters, request body and answers, and the schemas of the JSON
// shapes. Pure function.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

namespace phri::server {

// routes: (method, OpenAPI path) pairs, e.g. ("GET", "/api/v1/jobs/{id}"). A route without a
// description of its own still appears, with a generic one.
nlohmann::json openapi_document(const std::vector<std::pair<std::string, std::string>>& routes,
                                const std::string& version);

}  // namespace phri::server
