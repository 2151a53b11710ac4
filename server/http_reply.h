// Writing API answers: JSON bodies (invalid UTF-8 in echoed input is replaced, never thrown)
// and error bodies. Stateless; safe from several threads.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "http.h"
#include "http_errors.h"

namespace phri::server {

// Compact JSON text; invalid UTF-8 becomes U+FFFD.
std::string dump_json(const nlohmann::json& value);

// Sets status and the JSON body (application/json).
void write_json(httplib::Response& res, int status, const nlohmann::json& body);

// Sets the error's status and body and, for 401, WWW-Authenticate.
void write_error(httplib::Response& res, const ApiError& error);

}  // namespace phri::server
