// Unpacking a dataset archive (an upload to POST /datasets/import, a worker's download): a .tar.gz
// (or plain .tar) of a docs/formats.md#dataset-folder folder, read with libarchive into a fresh
// folder. Only regular files and folders are taken; absolute paths, "..", links and devices are
// refused, as are archives beyond the limits, so that nothing is written outside the target folder.
// Stateless; safe from several threads.
#pragma once

#include <cstdint>
#include <string>

#include "phri/status.h"

namespace phri::server {

struct ArchiveLimits {
  int64_t max_entries = 20000;
  int64_t max_bytes = int64_t{2} << 30;  // uncompressed, all files together
};

// Unpacks the archive in the file at path into dest (which must not exist yet), read a block at
// a time, and returns the folder holding manifest.json: dest itself or its only top-level
// folder. InvalidArgument naming the entry for anything refused or unreadable; IoError when the
// disk fails.
Result<std::string> unpack_dataset_archive_file(const std::string& path, const std::string& dest,
                                                const ArchiveLimits& limits = {});

}  // namespace phri::server
