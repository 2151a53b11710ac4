// The dashboard's static files (web/): GET and HEAD of a path under one root folder, with a MIME
// type by extension, an ETag (If-None-Match gives 304) and "Cache-Control: no-cache".
//
// A URL path is resolved segment by segment: "..", ".", hidden names (".git"), node_modules,
// backslashes, NUL bytes and unknown extensions name nothing, and the file's real path (symlinks
// followed) must still lie under the root's. Bodies are streamed from the open file with a known
// length, which httplib sends as they are: it would otherwise brotli-compress every text answer
// per request at its slowest setting (seconds for plotly.min.js). Thread-safe: const after
// construction.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "http/httplib.h"

namespace phri::server {

// The Content-Type for a file name by its extension; empty for one the dashboard does not serve.
std::string static_mime_type(const std::string& file_name);

class StaticFiles {
 public:
  // root: the folder to serve; missing or empty: serves nothing.
  explicit StaticFiles(const std::string& root);

  bool enabled() const { return !root_.empty(); }

  // The real path of the regular file that url_path (already percent-decoded) names under the
  // root; "/" and folders mean their index.html. nullopt when it names nothing servable.
  std::optional<std::filesystem::path> resolve(const std::string& url_path) const;

  // Answers req (GET or HEAD) when its path names a file: 200 with the body, or 304. False, with
  // res untouched, when it names none.
  bool serve(const httplib::Request& req, httplib::Response& res) const;

 private:
  std::filesystem::path root_;  // canonical; empty when disabled
};

}  // namespace phri::server
