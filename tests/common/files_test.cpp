// write_file_atomic: what it does to what is already at the path (a regular file, a symbolic
// link, a FIFO standing in for a device such as /dev/null, a directory).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>

#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"

using namespace robocut;
using robocut::common::read_file;
using robocut::common::write_file_atomic;

namespace {

struct TempDir {
  std::string path;
  TempDir() {
    std::string t = (std::filesystem::temp_directory_path() / "robocut_files_XXXXXX").string();
    if (mkdtemp(t.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path = t;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
};

bool is_fifo(const std::string& p) {
  struct stat st {};
  return ::lstat(p.c_str(), &st) == 0 && S_ISFIFO(st.st_mode);
}

}  // namespace

TEST(WriteFileAtomic, ReplacesARegularFileAndLeavesNoTemporaryBehind) {
  TempDir d;
  const std::string f = d.path + "/model";
  write_file_atomic(f, "old");
  write_file_atomic(f, "new");
  EXPECT_EQ(read_file(f), "new");
  int entries = 0;
  for (const auto& e : std::filesystem::directory_iterator(d.path)) {
    (void)e;
    ++entries;
  }
  EXPECT_EQ(entries, 1);
}

// The rename over a device node replaced the node: as root, `--out /dev/null` left /dev/null a
// regular file holding the model. A FIFO stands in for the device (no mknod in a test).
TEST(WriteFileAtomic, WritesADeviceOrFifoInPlaceInsteadOfReplacingIt) {
  TempDir d;
  const std::string fifo = d.path + "/sink", alias = d.path + "/sink_alias";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // A second name for the FIFO: if it were replaced, the blocked reader is released through it
  // and the test fails instead of hanging.
  ASSERT_EQ(::link(fifo.c_str(), alias.c_str()), 0);
  std::string received;
  std::thread reader([&] { received = read_file(alias); });  // opens, reads to the writer's close
  write_file_atomic(fifo, "model bytes");
  const bool still_fifo = is_fifo(fifo);
  if (!still_fifo) {
    const int fd = ::open(alias.c_str(), O_WRONLY);
    if (fd >= 0) ::close(fd);
  }
  reader.join();
  EXPECT_TRUE(still_fifo) << "the FIFO was replaced by a file";
  EXPECT_EQ(received, "model bytes");
}

TEST(WriteFileAtomic, FollowsASymbolicLinkAndKeepsTheLink) {
  TempDir d;
  const std::string target = d.path + "/ppo_v2.model", link = d.path + "/current.model";
  write_file_atomic(target, "v1");
  std::filesystem::create_symlink("ppo_v2.model", link);
  write_file_atomic(link, "v2");
  EXPECT_TRUE(std::filesystem::is_symlink(link));
  EXPECT_EQ(read_file(target), "v2");
  // A dangling link: the file it names is created.
  const std::string dangling = d.path + "/next.model";
  std::filesystem::create_symlink("created.model", dangling);
  write_file_atomic(dangling, "v3");
  EXPECT_TRUE(std::filesystem::is_symlink(dangling));
  EXPECT_EQ(read_file(d.path + "/created.model"), "v3");
  // A loop of links is refused, not followed for ever.
  std::filesystem::create_symlink("b", d.path + "/a");
  std::filesystem::create_symlink("a", d.path + "/b");
  try {
    write_file_atomic(d.path + "/a", "x");
    FAIL() << "no throw";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("symbolic links"), std::string::npos) << e.what();
  }
}

TEST(WriteFileAtomic, RefusesADirectoryNamingIt) {
  TempDir d;
  try {
    write_file_atomic(d.path, "x");
    FAIL() << "no throw";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("is a directory"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(d.path), std::string::npos) << e.what();
  }
  EXPECT_TRUE(std::filesystem::is_directory(d.path));
}

TEST(WriteFileAtomic, ADirectoryThatDoesNotExistIsAnIoErrorNamingThePath) {
  TempDir d;
  const std::string f = d.path + "/no/such/dir/model";
  try {
    write_file_atomic(f, "x");
    FAIL() << "no throw";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(f), std::string::npos) << e.what();
  }
}
