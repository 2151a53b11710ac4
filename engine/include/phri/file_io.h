// Files of the data folder: atomic writes (temporary name, flush, rename), whole-file reads,
// and the check that a path stays inside a folder. Stateless; safe from several threads.
#pragma once

#include <cstdint>
#include <string>

#include "phri/status.h"

namespace phri::server {

// Writes bytes to "<path>.tmp", flushes it to disk, renames it over path and flushes the
// folder entry. IoError naming the file on any failure (the temporary file is removed).
Status write_file_atomic(const std::string& path, const std::string& bytes);

// Flushes an existing file (or folder) to disk, renames it to `to` and flushes the folder that
// now holds it.
Status rename_durable(const std::string& from, const std::string& to);

// Flushes a file's data to disk. IoError when it cannot be opened or flushed.
Status sync_file(const std::string& path);

// The whole file. NotFound when it does not exist, IoError when it cannot be read.
Result<std::string> read_file(const std::string& path);

// Creates the folder and its parents when missing.
Status make_dirs(const std::string& path);

// Removes a file or a folder tree; a missing path is not an error.
Status remove_all(const std::string& path);

// True when `path`, with symbolic links and ".." resolved, lies inside `root` (also resolved).
bool is_inside(const std::string& root, const std::string& path);

// 64-bit FNV-1a hash of a file's bytes as 16 hex digits (checkpoint ETags).
Result<std::string> file_digest(const std::string& path);

}  // namespace phri::server
