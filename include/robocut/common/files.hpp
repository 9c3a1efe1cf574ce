// File helpers for data that must survive: atomic replacement and checksums.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace robocut::common {

/// FNV-1a 64-bit hash of `data`.
std::uint64_t fnv1a64(std::string_view data) noexcept;
/// The same as 16 lower-case hex digits.
std::string fnv1a64_hex(std::string_view data);

/// Replace `path` with `content` atomically: write a temporary file in the same directory, fsync
/// it, rename it over `path`, fsync the directory. A crash leaves the old file or the new one,
/// never a partial one. A symbolic link is followed (the file it names is replaced, the link
/// stays); an existing device or FIFO (/dev/null, a pipe) is written in place, not replaced; a
/// directory is refused. Throws IoError naming the path and errno.
void write_file_atomic(const std::string& path, std::string_view content);

/// Whole file as a string; throws IoError naming the path.
std::string read_file(const std::string& path);

}  // namespace robocut::common
