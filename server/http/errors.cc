#include "http/errors.h"

namespace phri::server {

ApiError ApiError::bad_request(std::string code, std::string message, std::string field) {
  return {400, std::move(code), std::move(message), std::move(field)};
}

ApiError ApiError::not_found(std::string message, std::string field) {
  return {404, "not_found", std::move(message), std::move(field)};
}

ApiError ApiError::conflict(std::string message, std::string field) {
  return {409, "conflict", std::move(message), std::move(field)};
}

ApiError ApiError::payload_too_large(size_t limit) {
  return {413, "payload_too_large",
          "the request body is larger than the limit of " + std::to_string(limit) + " bytes",
          "body"};
}

ApiError ApiError::gone(std::string code, std::string message, std::string field) {
  return {410, std::move(code), std::move(message), std::move(field)};
}

ApiError ApiError::unauthorized() {
  return {401, "unauthorized", "this request needs the header Authorization: Bearer <token>",
          "Authorization"};
}

bool is_storage_full(const std::string& message) {
  // strerror(ENOSPC), (EDQUOT), (EFBIG: ulimit -f) and SQLite's SQLITE_FULL.
  for (const char* sign : {"No space left on device", "Disk quota exceeded", "File too large",
                           "database or disk is full"}) {
    if (message.find(sign) != std::string::npos) return true;
  }
  return false;
}

ApiError ApiError::from(const Status& status) {
  switch (status.code()) {
    case Status::Code::kOk:
    case Status::Code::kInternal:
    case Status::Code::kIoError:
      if (is_storage_full(status.message())) {
        return {507, "insufficient_storage",
                "the server's disk is full, nothing was stored: " + status.message(),
                status.field()};
      }
      return {500, "internal", status.message(), status.field()};
    case Status::Code::kInvalidArgument:
      return {400, "invalid_argument", status.message(), status.field()};
    case Status::Code::kNotFound:
      return {404, "not_found", status.message(), status.field()};
    case Status::Code::kFailedPrecondition:
    case Status::Code::kCancelled:
      return {409, "conflict", status.message(), status.field()};
  }
  return {500, "internal", status.message(), status.field()};
}

nlohmann::json to_json(const ApiError& error) {
  nlohmann::json field =
      error.field.empty() ? nlohmann::json(nullptr) : nlohmann::json(error.field);
  return {{"error", {{"code", error.code}, {"message", error.message}, {"field", field}}}};
}

}  // namespace phri::server
