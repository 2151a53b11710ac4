#include "data/archive_import.h"

#include <archive.h>
#include <archive_entry.h>

#include <filesystem>
#include <fstream>
#include <memory>

#include "phri/file_io.h"

namespace phri::server {
namespace {

namespace fs = std::filesystem;

struct ArchiveCloser {
  void operator()(archive* a) const { archive_read_free(a); }
};

// A relative path of plain names: no root, no "." or ".." parts, no empty names.
Result<fs::path> safe_relative(const std::string& name) {
  if (name.empty()) return Status::InvalidArgument("the archive has an entry without a name");
  const fs::path p(name);
  if (p.is_absolute() || p.has_root_name() || p.has_root_directory()) {
    return Status::InvalidArgument("archive entry \"" + name + "\" has an absolute path");
  }
  fs::path out;
  for (const fs::path& part : p) {
    const std::string s = part.string();
    if (s.empty() || s == ".") continue;
    if (s == "..") {
      return Status::InvalidArgument("archive entry \"" + name + "\" leads outside its folder");
    }
    out /= part;
  }
  return out;
}

Status copy_data(archive* a, const fs::path& target, int64_t* budget) {
  std::ofstream out(target, std::ios::binary | std::ios::trunc);
  if (!out) return Status::IoError(target.string() + ": cannot open for writing");
  const void* buf = nullptr;
  size_t size = 0;
  la_int64_t offset = 0;
  for (;;) {
    const int rc = archive_read_data_block(a, &buf, &size, &offset);
    if (rc == ARCHIVE_EOF) break;
    if (rc != ARCHIVE_OK) {
      return Status::InvalidArgument(std::string("the archive is damaged: ") +
                                     archive_error_string(a));
    }
    *budget -= static_cast<int64_t>(size);
    if (*budget < 0) return Status::InvalidArgument("the archive unpacks to more than the limit");
    out.write(static_cast<const char*>(buf), static_cast<std::streamsize>(size));
  }
  out.close();
  if (!out) return Status::IoError(target.string() + ": write failed");
  return sync_file(target.string());
}

// Entries that clash (a file where a folder is needed, a name given twice as file and folder)
// are the archive's fault, not the disk's.
Status unpack_error(const std::string& name, const Status& s) {
  if (s.code() == Status::Code::kInvalidArgument) return s;
  return Status::InvalidArgument("archive entry \"" + name +
                                 "\" cannot be unpacked (it clashes with another entry)");
}

Result<std::string> manifest_folder(const fs::path& dest) {
  std::error_code ec;
  if (fs::is_regular_file(dest / "manifest.json", ec)) return dest.string();
  fs::path only;
  int folders = 0;
  for (const auto& entry : fs::directory_iterator(dest, ec)) {
    if (entry.is_directory()) {
      only = entry.path();
      ++folders;
    }
  }
  if (folders == 1 && fs::is_regular_file(only / "manifest.json", ec)) return only.string();
  return Status::InvalidArgument(
      "the archive has no manifest.json at its top or in its only top-level folder");
}

using ArchivePtr = std::unique_ptr<archive, ArchiveCloser>;

// A reader of .tar.gz and plain .tar.
ArchivePtr tar_reader() {
  ArchivePtr a(archive_read_new());
  archive_read_support_filter_gzip(a.get());
  archive_read_support_filter_none(a.get());
  archive_read_support_format_tar(a.get());
  return a;
}

// Unpacks the opened archive into dest (made here; it must not exist yet).
Result<std::string> unpack(const ArchivePtr& a, const std::string& dest,
                           const ArchiveLimits& limits) {
  std::error_code ec;
  if (fs::exists(dest, ec)) return Status::Internal(dest + ": already exists");
  Status s = make_dirs(dest);
  if (!s.ok()) return s;
  int64_t entries = 0;
  int64_t budget = limits.max_bytes;
  for (;;) {
    archive_entry* entry = nullptr;
    const int rc = archive_read_next_header(a.get(), &entry);
    if (rc == ARCHIVE_EOF) break;
    if (rc != ARCHIVE_OK && rc != ARCHIVE_WARN) {
      return Status::InvalidArgument(std::string("the body is not a readable .tar.gz archive: ") +
                                     archive_error_string(a.get()));
    }
    if (++entries > limits.max_entries) {
      return Status::InvalidArgument("the archive has more than " +
                                     std::to_string(limits.max_entries) + " entries");
    }
    const char* raw = archive_entry_pathname(entry);
    const std::string name = raw ? raw : "";
    Result<fs::path> rel = safe_relative(name);
    if (!rel.ok()) return rel.status();
    if (rel->empty()) continue;  // "./"
    const fs::path target = fs::path(dest) / *rel;
    const mode_t type = archive_entry_filetype(entry);
    if (type == AE_IFDIR) {
      s = make_dirs(target.string());
      if (!s.ok()) return unpack_error(name, s);
      continue;
    }
    if (type != AE_IFREG) {
      return Status::InvalidArgument("archive entry \"" + name +
                                     "\" is not a regular file or folder (links are refused)");
    }
    s = make_dirs(target.parent_path().string());
    if (s.ok()) s = copy_data(a.get(), target, &budget);
    if (!s.ok()) return unpack_error(name, s);
  }
  return manifest_folder(dest);
}

Status not_an_archive(const ArchivePtr& a) {
  return Status::InvalidArgument(std::string("the body is not a .tar.gz archive: ") +
                                 archive_error_string(a.get()));
}

}  // namespace

Result<std::string> unpack_dataset_archive_file(const std::string& path, const std::string& dest,
                                                const ArchiveLimits& limits) {
  ArchivePtr a = tar_reader();
  if (archive_read_open_filename(a.get(), path.c_str(), size_t{1} << 16) != ARCHIVE_OK) {
    return not_an_archive(a);
  }
  return unpack(a, dest, limits);
}

}  // namespace phri::server
