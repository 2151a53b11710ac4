// Files as the engine and the server write and read them: atomic writes (temporary name, flush,
// rename, the folder flushed), whole-file reads, folders made and removed, the check that a
// path stays inside a folder, and a file's digest. Stateless; safe from several threads.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "phri/status.h"

namespace phri {

// Writes bytes to "<path>.tmp", flushes it to disk, renames it over path and flushes the
// folder entry. IoError naming the file on any failure (the temporary file is removed).
Status write_file_atomic(const std::string& path, std::string_view bytes);

// Flushes an existing file (or folder) to disk, renames it to `to` and flushes the folder that
// now holds it.
Status rename_durable(const std::string& from, const std::string& to);

// Flushes a file's data to disk. IoError when it cannot be opened or flushed.
Status sync_file(const std::string& path);

// The whole file. NotFound when it is not a regular file, IoError when it cannot be read.
// Messages name the file as `name` (default: its path).
Result<std::string> read_file(const std::string& path, const std::string& name = "");

// Creates the folder and its parents when missing.
Status make_dirs(const std::string& path);

// Removes a file or a folder tree; a missing path is not an error.
Status remove_all(const std::string& path);

// True when `path`, with symbolic links and ".." resolved, lies inside `root` (also resolved).
bool is_inside(const std::string& root, const std::string& path);

// 64-bit FNV-1a hash of a file's bytes as 16 hex digits (checkpoint ETags).
Result<std::string> file_digest(const std::string& path);

}  // namespace phri
