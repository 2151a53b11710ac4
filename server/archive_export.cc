#include "archive_export.h"

#include <archive.h>
#include <archive_entry.h>

#include <algorithm>
#include <filesystem>
#include <memory>
#include <vector>

#include "file_io.h"

namespace phri::server {
namespace {

namespace fs = std::filesystem;

struct WriterCloser {
  void operator()(archive* a) const { archive_write_free(a); }
};
struct EntryCloser {
  void operator()(archive_entry* e) const { archive_entry_free(e); }
};

la_ssize_t append(archive*, void* out, const void* data, size_t size) {
  static_cast<std::string*>(out)->append(static_cast<const char*>(data), size);
  return static_cast<la_ssize_t>(size);
}

Status archive_error(archive* a, const std::string& what) {
  const char* why = archive_error_string(a);
  return Status::IoError("cannot pack " + what + (why ? std::string(": ") + why : ""));
}

}  // namespace

Result<std::string> pack_folder(const std::string& dir) {
  std::vector<fs::path> paths;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->is_regular_file() || it->is_directory()) paths.push_back(it->path());
  }
  if (ec) return Status::IoError("cannot list " + dir + ": " + ec.message());
  std::sort(paths.begin(), paths.end());

  std::string bytes;
  std::unique_ptr<archive, WriterCloser> a(archive_write_new());
  archive_write_set_format_pax_restricted(a.get());
  archive_write_set_bytes_in_last_block(a.get(), 1);
  if (archive_write_open(a.get(), &bytes, nullptr, append, nullptr) != ARCHIVE_OK) {
    return archive_error(a.get(), dir);
  }
  for (const fs::path& path : paths) {
    const std::string name = fs::relative(path, dir).generic_string();
    std::unique_ptr<archive_entry, EntryCloser> entry(archive_entry_new());
    archive_entry_set_pathname(entry.get(), name.c_str());
    std::string content;
    if (fs::is_directory(path)) {
      archive_entry_set_filetype(entry.get(), AE_IFDIR);
      archive_entry_set_perm(entry.get(), 0755);
    } else {
      Result<std::string> file = read_file(path.string());
      if (!file.ok()) return file.status();
      content = std::move(*file);
      archive_entry_set_filetype(entry.get(), AE_IFREG);
      archive_entry_set_perm(entry.get(), 0644);
      archive_entry_set_size(entry.get(), static_cast<la_int64_t>(content.size()));
    }
    if (archive_write_header(a.get(), entry.get()) != ARCHIVE_OK) {
      return archive_error(a.get(), name);
    }
    if (!content.empty() && archive_write_data(a.get(), content.data(), content.size()) !=
                                static_cast<la_ssize_t>(content.size())) {
      return archive_error(a.get(), name);
    }
  }
  if (archive_write_close(a.get()) != ARCHIVE_OK) return archive_error(a.get(), dir);
  return bytes;
}

}  // namespace phri::server
