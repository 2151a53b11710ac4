#include "data/archive_export.h"

#include <archive.h>
#include <archive_entry.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <vector>

#include "phri/file_io.h"

namespace phri::server {
namespace {

namespace fs = std::filesystem;

struct WriterCloser {
  void operator()(archive* a) const { archive_write_free(a); }
};
struct EntryCloser {
  void operator()(archive_entry* e) const { archive_entry_free(e); }
};

Status archive_error(archive* a, const std::string& what) {
  const char* why = archive_error_string(a);
  return Status::IoError("cannot pack " + what + (why ? std::string(": ") + why : ""));
}

// Copies the file at path into the archive's current entry, a chunk at a time.
Status copy_into(archive* a, const fs::path& path, const std::string& name) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::IoError("cannot read " + path.string());
  std::vector<char> chunk(1 << 16);
  while (in) {
    in.read(chunk.data(), static_cast<std::streamsize>(chunk.size()));
    const auto got = static_cast<size_t>(in.gcount());
    if (got > 0 && archive_write_data(a, chunk.data(), got) != static_cast<la_ssize_t>(got)) {
      return archive_error(a, name);
    }
  }
  if (in.bad()) return Status::IoError("cannot read " + path.string());
  return Status::Ok();
}

Status write_archive(archive* a, const std::string& dir, const std::vector<fs::path>& paths) {
  for (const fs::path& path : paths) {
    const std::string name = fs::relative(path, dir).generic_string();
    std::unique_ptr<archive_entry, EntryCloser> entry(archive_entry_new());
    archive_entry_set_pathname(entry.get(), name.c_str());
    const bool folder = fs::is_directory(path);
    std::error_code ec;
    const uintmax_t size = folder ? 0 : fs::file_size(path, ec);
    if (ec) return Status::IoError("cannot read " + path.string() + ": " + ec.message());
    archive_entry_set_filetype(entry.get(), folder ? AE_IFDIR : AE_IFREG);
    archive_entry_set_perm(entry.get(), folder ? 0755 : 0644);
    if (!folder) archive_entry_set_size(entry.get(), static_cast<la_int64_t>(size));
    if (archive_write_header(a, entry.get()) != ARCHIVE_OK) return archive_error(a, name);
    if (!folder) {
      Status s = copy_into(a, path, name);
      if (!s.ok()) return s;
    }
  }
  if (archive_write_close(a) != ARCHIVE_OK) return archive_error(a, dir);
  return Status::Ok();
}

}  // namespace

Status pack_folder(const std::string& dir, const std::string& path) {
  std::vector<fs::path> paths;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->is_regular_file() || it->is_directory()) paths.push_back(it->path());
  }
  if (ec) return Status::IoError("cannot list " + dir + ": " + ec.message());
  std::sort(paths.begin(), paths.end());

  std::unique_ptr<archive, WriterCloser> a(archive_write_new());
  archive_write_set_format_pax_restricted(a.get());
  archive_write_set_bytes_in_last_block(a.get(), 1);
  Status s = archive_write_open_filename(a.get(), path.c_str()) == ARCHIVE_OK
                 ? write_archive(a.get(), dir, paths)
                 : archive_error(a.get(), dir);
  a.reset();  // closes the file
  if (!s.ok()) fs::remove(path, ec);
  return s;
}

}  // namespace phri::server
