// Writing API answers: JSON bodies (invalid UTF-8 in echoed input is replaced, never thrown)
// error bodies, and files sent as they are read. Stateless; safe from several threads.
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>

#include "http/errors.h"
#include "http/httplib.h"
#include "phri/status.h"

namespace phri::server {

// The headers every answer carries: Content-Security-Policy (only the server's own scripts,
// styles, images and connections; no framing), X-Content-Type-Options: nosniff,
// Referrer-Policy: no-referrer, X-Frame-Options: DENY.
const httplib::Headers& security_headers();

// Compact JSON text; invalid UTF-8 becomes U+FFFD.
std::string dump_json(const nlohmann::json& value);

// Sets status and the JSON body (application/json).
void write_json(httplib::Response& res, int status, const nlohmann::json& body);

// Sets the error's status and body and, for 401, WWW-Authenticate.
void write_error(httplib::Response& res, const ApiError& error);

// Sets status 200 and a body of the file's first size bytes, read from it a chunk at a time
// as the answer goes out (never whole in memory). IoError when the file cannot be opened.
Status write_file_body(httplib::Response& res, const std::string& path, size_t size,
                       const std::string& type);

}  // namespace phri::server
