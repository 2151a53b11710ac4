// Packing a folder (a docs/formats.md#dataset-folder dataset) into a tar archive on disk, the form
// unpack_dataset_archive_file reads back: regular files and folders only, paths relative to the
// folder, in sorted order so that the same folder always gives the same bytes. Files are copied
// a chunk at a time: packing needs no memory in proportion to the folder. Stateless.
#pragma once

#include <string>

#include "phri/status.h"

namespace phri::server {

// Writes the tar archive of everything under dir to a new file at path (replaced if it
// exists). IoError naming the file that cannot be read or written; path is then removed.
Status pack_folder(const std::string& dir, const std::string& path);

}  // namespace phri::server
