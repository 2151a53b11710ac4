#include "http/static_files.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <memory>
#include <vector>

namespace phri::server {
namespace fs = std::filesystem;
namespace {

// Exact "application/javascript" (and text/*) would make httplib compress; the charset keeps it
// from matching even when a body reaches it another way.
struct MimeEntry {
  const char* ext;
  const char* type;
};
constexpr MimeEntry kMimeTypes[] = {
    {".html", "text/html; charset=utf-8"},
    {".js", "application/javascript; charset=utf-8"},
    {".mjs", "application/javascript; charset=utf-8"},
    {".css", "text/css; charset=utf-8"},
    {".map", "application/json; charset=utf-8"},
    {".svg", "image/svg+xml"},
    {".png", "image/png"},
    {".ico", "image/x-icon"},
    {".woff2", "font/woff2"},
    {".txt", "text/plain; charset=utf-8"},
};

bool servable_segment(const std::string& s) {
  if (s.empty() || s[0] == '.' || s == "node_modules") return false;
  for (const char c : s) {
    if (c == '\0' || c == '\\' || static_cast<unsigned char>(c) < 0x20) return false;
  }
  return true;
}

// True when inner is root or lies below it; both canonical.
bool is_under(const fs::path& root, const fs::path& inner) {
  auto r = root.begin();
  auto i = inner.begin();
  for (; r != root.end(); ++r, ++i) {
    if (i == inner.end() || *r != *i) return false;
  }
  return true;
}

// If-None-Match: a list of entity tags or "*"; weak comparison (a W/ prefix is ignored).
bool etag_matches(const std::string& header, const std::string& etag) {
  size_t start = 0;
  while (start <= header.size()) {
    size_t comma = header.find(',', start);
    if (comma == std::string::npos) comma = header.size();
    std::string tag = header.substr(start, comma - start);
    const size_t b = tag.find_first_not_of(" \t");
    const size_t e = tag.find_last_not_of(" \t");
    tag = b == std::string::npos ? "" : tag.substr(b, e - b + 1);
    if (tag.compare(0, 2, "W/") == 0) tag = tag.substr(2);
    if (tag == "*" || tag == etag) return true;
    start = comma + 1;
  }
  return false;
}

struct FileHandle {
  explicit FileHandle(int f) : fd(f) {}
  ~FileHandle() {
    if (fd >= 0) ::close(fd);
  }
  FileHandle(const FileHandle&) = delete;
  FileHandle& operator=(const FileHandle&) = delete;
  int fd;
};

}  // namespace

std::string static_mime_type(const std::string& file_name) {
  for (const MimeEntry& m : kMimeTypes) {
    const size_t n = std::char_traits<char>::length(m.ext);
    if (file_name.size() > n && file_name.compare(file_name.size() - n, n, m.ext) == 0) {
      return m.type;
    }
  }
  return "";
}

StaticFiles::StaticFiles(const std::string& root) {
  if (root.empty()) return;
  std::error_code ec;
  fs::path canonical = fs::canonical(root, ec);
  if (!ec && fs::is_directory(canonical, ec)) root_ = std::move(canonical);
}

std::optional<fs::path> StaticFiles::resolve(const std::string& url_path) const {
  if (root_.empty() || url_path.empty() || url_path[0] != '/') return std::nullopt;
  fs::path candidate = root_;
  size_t start = 1;
  while (start < url_path.size()) {
    size_t slash = url_path.find('/', start);
    if (slash == std::string::npos) slash = url_path.size();
    const std::string segment = url_path.substr(start, slash - start);
    if (!servable_segment(segment)) return std::nullopt;
    candidate /= segment;
    start = slash + 1;
  }
  std::error_code ec;
  if (url_path.back() == '/' || fs::is_directory(candidate, ec)) candidate /= "index.html";
  const fs::path real = fs::canonical(candidate, ec);
  if (ec || !is_under(root_, real) || !fs::is_regular_file(real, ec)) return std::nullopt;
  if (static_mime_type(real.filename().string()).empty()) return std::nullopt;
  return real;
}

bool StaticFiles::serve(const httplib::Request& req, httplib::Response& res) const {
  const std::optional<fs::path> path = resolve(req.path);
  if (!path) return false;
  // O_NOFOLLOW: the canonical path has no link left; one put there since is not followed.
  auto file =
      std::make_shared<FileHandle>(::open(path->c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW));
  struct stat st {};
  if (file->fd < 0 || ::fstat(file->fd, &st) != 0 || !S_ISREG(st.st_mode)) return false;
  char etag[96];
  std::snprintf(etag, sizeof etag, "\"%llx-%llx-%llx\"", static_cast<unsigned long long>(st.st_ino),
                static_cast<unsigned long long>(st.st_size),
                static_cast<unsigned long long>(st.st_mtim.tv_sec) * 1000000000ull +
                    static_cast<unsigned long long>(st.st_mtim.tv_nsec));
  res.set_header("ETag", etag);
  res.set_header("Cache-Control", "no-cache");
  if (req.has_header("If-None-Match") &&
      etag_matches(req.get_header_value("If-None-Match"), etag)) {
    res.status = 304;
    return true;
  }
  res.status = 200;
  const size_t size = static_cast<size_t>(st.st_size);
  const std::string type = static_mime_type(path->filename().string());
  if (size == 0) {
    res.set_content("", type);
    return true;
  }
  res.set_content_provider(
      size, type, [file](size_t offset, size_t length, httplib::DataSink& sink) {
        std::vector<char> buf(std::min<size_t>(length, size_t{1} << 16));
        const ssize_t got = ::pread(file->fd, buf.data(), buf.size(), static_cast<off_t>(offset));
        if (got <= 0) return false;
        return sink.write(buf.data(), static_cast<size_t>(got));
      });
  return true;
}

}  // namespace phri::server
