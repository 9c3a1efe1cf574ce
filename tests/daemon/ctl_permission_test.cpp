// robocutctl's hint when the socket refuses it names the group the socket really belongs to (the
// daemon's --command-group), not a hard-coded one. Run as an unprivileged user in a child.
#include <fcntl.h>
#include <grp.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <iterator>
#include <string>

#include "daemon_fixture.hpp"

TEST(Robocutctl, APermissionHintNamesTheGroupTheSocketBelongsTo) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to run the client as another user";
  const std::string dir = robocut::test::fresh_dir("ctl-permission");
  ::chmod(dir.c_str(), 0755);
  const std::string path = dir + "/d.sock";
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);  // NOLINT
  ASSERT_EQ(::listen(fd, 1), 0);
  // A group that is not "robocut": gid 1 ("daemon" on Debian).
  const group* g = ::getgrgid(1);
  ASSERT_NE(g, nullptr);
  const std::string name = g->gr_name;
  ASSERT_EQ(::chown(path.c_str(), 0, 1), 0);
  ASSERT_EQ(::chmod(path.c_str(), 0660), 0);
  const std::string err = dir + "/ctl.err";
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0666);
    if (e >= 0) ::dup2(e, STDERR_FILENO);
    if (::setgroups(0, nullptr) != 0 || ::setgid(65534) != 0 || ::setuid(65534) != 0) ::_exit(99);
    ::execl(ROBOCUT_BIN_DIR "/robocutctl", "robocutctl", "--socket", path.c_str(), "status",
            static_cast<char*>(nullptr));
    ::_exit(127);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ::close(fd);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_NE(WEXITSTATUS(status), 0);
  std::ifstream in(err);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("Permission denied"), std::string::npos) << text;
  EXPECT_NE(text.find("group '" + name + "'"), std::string::npos) << text;
  EXPECT_EQ(text.find("group robocut"), std::string::npos) << text;
}
