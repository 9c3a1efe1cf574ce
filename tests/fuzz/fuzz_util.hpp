#pragma once
// Helpers for the libFuzzer targets (tests/fuzz/*_fuzz.cpp; tools/fuzz.sh builds and runs them).
#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "robocut/common/files.hpp"

namespace robocut::fuzz {

/// The input as a file the loaders can open by path: an anonymous memory file, reached as
/// /proc/self/fd/N (no disk, nothing left behind). One per process, rewritten for each input.
inline std::string as_file(const std::uint8_t* data, std::size_t size) {
  static const int fd = [] {
    const int f = ::memfd_create("robocut-fuzz", 0);
    if (f < 0) {
      std::perror("memfd_create");
      std::abort();
    }
    return f;
  }();
  if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, data, size, 0) != static_cast<ssize_t>(size)) {
    std::perror("fuzz input file");
    std::abort();
  }
  return "/proc/self/fd/" + std::to_string(fd);
}

/// A model file (magic line, "checksum fnv1a64 <hex>", body) with its checksum line recomputed,
/// so that mutated bodies reach the parser behind the checksum. Inputs without two lines stay as
/// they are.
inline std::string with_valid_checksum(const std::string& in) {
  const auto a = in.find('\n');
  if (a == std::string::npos) return in;
  const auto b = in.find('\n', a + 1);
  if (b == std::string::npos) return in;
  const std::string body = in.substr(b + 1);
  return in.substr(0, a + 1) + "checksum fnv1a64 " + common::fnv1a64_hex(body) + "\n" + body;
}

}  // namespace robocut::fuzz
