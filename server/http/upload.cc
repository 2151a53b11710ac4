#include "http/upload.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

#include "phri/file_io.h"

namespace phri::server {

Result<ReceivedBody> receive_body_to_file(const httplib::ContentReader& body,
                                          const std::string& path, int64_t max_bytes) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(path.c_str(), "wbx"),
                                                       &std::fclose);
  if (!file)
    return Status::IoError(path + ": cannot create the upload file: " + std::strerror(errno));
  ReceivedBody received;
  bool write_failed = false;
  std::string why;  // strerror of the failed write: ENOSPC answers 507
  const bool complete = body([&](const char* data, size_t length) {
    if (static_cast<int64_t>(length) > max_bytes - received.bytes) {
      received.too_large = true;
      return false;
    }
    if (std::fwrite(data, 1, length, file.get()) != length) {
      write_failed = true;
      why = std::strerror(errno);
      return false;
    }
    received.bytes += static_cast<int64_t>(length);
    return true;
  });
  const bool closed = std::fclose(file.release()) == 0;  // buffered bytes may fail only here
  if (!closed && why.empty()) why = std::strerror(errno);
  if (received.too_large || write_failed || !closed || !complete) remove_all(path);
  if (received.too_large) return received;
  if (write_failed || !closed) return Status::IoError(path + ": write failed: " + why);
  if (!complete) {
    return Status::InvalidArgument("the body ended before its announced length").with_field("body");
  }
  return received;
}

Refusal receive_upload(const httplib::ContentReader& body, const std::string& path,
                       size_t max_bytes, httplib::Response& res, int64_t* bytes) {
  Result<ReceivedBody> received = receive_body_to_file(body, path, static_cast<int64_t>(max_bytes));
  if (!received.ok() || received->too_large) res.set_header("Connection", "close");
  if (!received.ok()) return ApiError::from(received.status());
  if (received->too_large) return ApiError::payload_too_large(max_bytes);
  *bytes = received->bytes;
  return std::nullopt;
}

void discard_body(const httplib::ContentReader& body) {
  body([](const char*, size_t) { return true; });
}

httplib::ContentReader empty_body() {
  return httplib::ContentReader(
      [](httplib::ContentReceiver) { return true; },
      [](httplib::MultipartContentHeader, httplib::ContentReceiver) { return true; });
}

}  // namespace phri::server
