#include "robocut/common/files.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "robocut/common/error.hpp"

namespace robocut::common {

std::uint64_t fnv1a64(std::string_view data) noexcept {
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : data) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  return h;
}

std::string fnv1a64_hex(std::string_view data) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(fnv1a64(data)));
  return buf;
}

namespace {

// All of `content` to `fd`, through short writes and EINTR; false with errno set on an error.
bool write_all(int fd, std::string_view content) noexcept {
  std::size_t off = 0;
  while (off < content.size()) {
    const ssize_t n = ::write(fd, content.data() + off, content.size() - off);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    off += static_cast<std::size_t>(n);
  }
  return true;
}

// Write `content` to an existing device or FIFO through open(2): what `--out /dev/null` means.
void write_in_place(const std::string& path, std::string_view content) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) throw IoError("cannot open '" + path + "' for writing: " + errno_text(errno));
  if (!write_all(fd, content)) {
    const int e = errno;
    ::close(fd);
    throw IoError("writing '" + path + "': " + errno_text(e));
  }
  if (::close(fd) != 0) throw IoError("closing '" + path + "': " + errno_text(errno));
}

}  // namespace

void write_file_atomic(const std::string& path, std::string_view content) {
  // What is there already decides how to replace it. A rename over a device node replaces the
  // node itself (run as root, `--out /dev/null` turned /dev/null into a regular file), and over a
  // symbolic link replaces the link, not the file it names.
  struct stat link_st {};
  if (::lstat(path.c_str(), &link_st) == 0) {
    struct stat st {};
    const bool target_exists = ::stat(path.c_str(), &st) == 0;
    if (target_exists && S_ISDIR(st.st_mode))
      throw IoError("cannot write '" + path + "': it is a directory");
    if (target_exists && !S_ISREG(st.st_mode)) {
      write_in_place(path, content);  // a device or FIFO: no temporary file, no rename
      return;
    }
    if (S_ISLNK(link_st.st_mode)) {
      // Follow the chain by hand: a dangling link names the file to create, which canonical()
      // cannot resolve.
      std::filesystem::path p = path;
      const auto is_link = [](const std::filesystem::path& q) {
        std::error_code ec;  // a path that cannot be examined is not a link: open() will say why
        return std::filesystem::is_symlink(std::filesystem::symlink_status(q, ec));
      };
      for (int hops = 0; is_link(p); ++hops) {
        if (hops == 40) throw IoError("too many levels of symbolic links at '" + path + "'");
        std::error_code ec;
        const auto t = std::filesystem::read_symlink(p, ec);
        if (ec)
          throw IoError("cannot read the symbolic link '" + p.string() + "': " + ec.message());
        p = t.is_absolute() ? t : p.parent_path() / t;
      }
      write_file_atomic(p.string(), content);  // not a link: no further recursion
      return;
    }
  }
  const auto slash = path.rfind('/');
  const std::string dir =
      slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  std::string tmpl = path + ".tmp.XXXXXX";
  const int fd = mkstemp(tmpl.data());
  if (fd < 0)
    throw IoError("cannot create a temporary file next to '" + path + "': " + errno_text(errno));
  auto fail = [&](const char* what) {
    const int e = errno;
    ::close(fd);
    ::unlink(tmpl.c_str());
    throw IoError(std::string(what) + " '" + tmpl + "' for '" + path + "': " + errno_text(e));
  };
  if (!write_all(fd, content)) fail("writing");
  if (::fchmod(fd, 0644) != 0) fail("setting the mode of");
  if (::fsync(fd) != 0) fail("syncing");
  if (::close(fd) != 0) {
    const int e = errno;
    ::unlink(tmpl.c_str());
    throw IoError("closing '" + tmpl + "': " + errno_text(e));
  }
  if (::rename(tmpl.c_str(), path.c_str()) != 0) {
    const int e = errno;
    ::unlink(tmpl.c_str());
    throw IoError("renaming '" + tmpl + "' to '" + path + "': " + errno_text(e));
  }
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot open '" + path + "': " + errno_text(errno));
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace robocut::common
