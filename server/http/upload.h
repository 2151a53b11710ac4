// Receiving a request body into a file as it arrives (POST /datasets/import), so that an upload
// never has to fit in memory. Stateless; safe from several threads.
#pragma once

#include <cstdint>
#include <string>

#include "http/errors.h"
#include "http/httplib.h"
#include "phri/status.h"

namespace phri::server {

struct ReceivedBody {
  int64_t bytes = 0;       // written to the file
  bool too_large = false;  // stopped beyond max_bytes (the rest of the body is left unread)
};

// Streams the body into a new file at path. A body beyond max_bytes is refused: too_large, the
// file removed. InvalidArgument (field "body") when the body ends before its announced length,
// IoError when the file cannot be written; the file is removed in both cases.
Result<ReceivedBody> receive_body_to_file(const httplib::ContentReader& body,
                                          const std::string& path, int64_t max_bytes);

// receive_body_to_file as an API answer: the body's size in *bytes, or the refusal (413 beyond
// max_bytes, the error's status otherwise) with "Connection: close" set on res, since the rest
// of the body may be left unread.
Refusal receive_upload(const httplib::ContentReader& body, const std::string& path,
                       size_t max_bytes, httplib::Response& res, int64_t* bytes);

// Reads and drops the whole body, so that the connection can carry the next request.
void discard_body(const httplib::ContentReader& body);

// A reader of an empty body (a request without one).
httplib::ContentReader empty_body();

}  // namespace phri::server
