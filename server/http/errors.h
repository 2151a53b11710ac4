// The API's error answers (docs/api.md): {"error": {"code", "message", "field"}} with a 4xx
// status for anything the client got wrong, 5xx only for faults of the server itself. Plain values;
// safe to copy between threads.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "phri/status.h"

namespace phri::server {

struct ApiError {
  int status = 400;
  std::string code;     // e.g. "unknown_field", "wrong_type", "out_of_range", "not_found"
  std::string message;  // one sentence for a person
  std::string field;    // the request field it is about ("config.lr", "id"); empty: none

  // 400 invalid_json, unknown_field, wrong_type, out_of_range, missing_field, invalid_argument.
  static ApiError bad_request(std::string code, std::string message, std::string field = "");
  static ApiError not_found(std::string message, std::string field = "id");
  // 409: the resource is not in a state that allows the request.
  static ApiError conflict(std::string message, std::string field = "");
  static ApiError payload_too_large(size_t limit);
  static ApiError unauthorized();
  // From an engine or store Status: InvalidArgument 400, NotFound 404, FailedPrecondition and
  // Cancelled 409; IoError and Internal are the server's faults, 500, or 507
  // insufficient_storage when the message says the disk is full (is_storage_full).
  static ApiError from(const Status& status);
  // 410: a stored file the resource needs is gone or no longer matches the digest recorded when
  // it was written (code "missing_file" or "corrupt_file"); the rest of the resource still reads.
  static ApiError gone(std::string code, std::string message, std::string field = "id");
};

// An answer that may be an error: nullopt means go on.
using Refusal = std::optional<ApiError>;

nlohmann::json to_json(const ApiError& error);

// True when an I/O error's message says the disk (or quota, or file size limit) is full.
bool is_storage_full(const std::string& message);

}  // namespace phri::server
