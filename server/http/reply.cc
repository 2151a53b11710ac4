#include "http/reply.h"

#include <algorithm>
#include <fstream>
#include <memory>

namespace phri::server {

const httplib::Headers& security_headers() {
  static const httplib::Headers headers = {
      {"Content-Security-Policy",
       "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
       "img-src 'self' data: blob:; connect-src 'self'; object-src 'none'; base-uri 'none'; "
       "frame-ancestors 'none'"},
      {"X-Content-Type-Options", "nosniff"},
      {"Referrer-Policy", "no-referrer"},
      {"X-Frame-Options", "DENY"}};
  return headers;
}

std::string dump_json(const nlohmann::json& value) {
  return value.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

void write_json(httplib::Response& res, int status, const nlohmann::json& body) {
  res.status = status;
  res.set_content(dump_json(body), "application/json");
}

void write_error(httplib::Response& res, const ApiError& error) {
  if (error.status == 401) res.set_header("WWW-Authenticate", "Bearer");
  write_json(res, error.status, to_json(error));
}

Status write_file_body(httplib::Response& res, const std::string& path, size_t size,
                       const std::string& type) {
  auto file = std::make_shared<std::ifstream>(path, std::ios::binary);
  if (!*file) return Status::IoError("cannot open " + path);
  res.status = 200;
  res.set_content_provider(size, type,
                           [file](size_t offset, size_t length, httplib::DataSink& sink) {
                             char buf[1 << 16];
                             file->clear();
                             file->seekg(static_cast<std::streamoff>(offset));
                             const size_t n = std::min(length, sizeof buf);
                             file->read(buf, static_cast<std::streamsize>(n));
                             const std::streamsize got = file->gcount();
                             if (got <= 0) return false;
                             return sink.write(buf, static_cast<size_t>(got));
                           });
  return Status::Ok();
}

}  // namespace phri::server
