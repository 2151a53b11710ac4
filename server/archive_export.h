// Packing a folder (a SPEC §7 dataset) into a tar archive in memory, the form
// unpack_dataset_archive reads back: regular files and folders only, paths relative to the
// folder, in sorted order so that the same folder always gives the same bytes. Stateless.
#pragma once

#include <string>

#include "phri/status.h"

namespace phri::server {

// The tar archive of everything under dir. IoError naming the file that cannot be read.
Result<std::string> pack_folder(const std::string& dir);

}  // namespace phri::server
