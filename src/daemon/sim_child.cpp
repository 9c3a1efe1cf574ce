#include "sim_child.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <spdlog/spdlog.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <thread>

#include "robocut/common/error.hpp"

namespace robocut::daemon {

using nlohmann::json;

std::string find_sim_executable(const std::string& configured) {
  if (!configured.empty()) return configured;
  std::error_code ec;
  const auto self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const auto beside = self.parent_path() / "robocut-sim";
    if (::access(beside.c_str(), X_OK) == 0) return beside.string();
  }
  return "robocut-sim";
}

namespace {

std::string exit_text(int status) {
  if (WIFEXITED(status)) return "exited with status " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return std::string("killed by signal ") + strsignal(WTERMSIG(status));
  return "ended";
}

}  // namespace

SimChild::SimChild(const SimChildOptions& o) : exe_(find_sim_executable(o.exe)), opt_(o) {
  std::vector<std::string> args{exe_};
  if (!o.config_file.empty()) args.insert(args.end(), {"--config", o.config_file});
  if (!o.foods_file.empty()) args.insert(args.end(), {"--foods", o.foods_file});
  if (!o.knives_file.empty()) args.insert(args.end(), {"--knives", o.knives_file});
  args.insert(args.end(), {"serve",
                           "--control-stdin",
                           "--food",
                           o.food,
                           "--knife",
                           "fruit",
                           "--seed",
                           std::to_string(o.seed),
                           "--rtde-port",
                           "0",
                           "--dashboard-port",
                           "0",
                           "--primary-port",
                           "0",
                           "--netft-port",
                           "0",
                           "--netft-rate",
                           std::to_string(o.netft_rate_hz),
                           "--rt-priority",
                           std::to_string(o.rt_priority),
                           "--sensor-mount-rpy"});
  for (const double a : o.sensor_mount_rpy_deg) args.push_back(fmt::format("{}", a));
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);

  int in[2], out[2], err[2];  // child's stdin, child's stdout, exec failure report
  if (::pipe2(in, O_CLOEXEC) != 0 || ::pipe2(out, O_CLOEXEC) != 0 || ::pipe2(err, O_CLOEXEC) != 0)
    throw IoError("robocutd --sim: pipe: " + errno_text(errno));
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) throw IoError("robocutd --sim: fork: " + errno_text(errno));
  if (pid == 0) {
    // Child: only async-signal-safe calls until exec.
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(127);  // the daemon died before the prctl
    sigset_t none;
    sigemptyset(&none);
    ::sigprocmask(SIG_SETMASK, &none, nullptr);
    ::signal(SIGPIPE, SIG_DFL);
    ::dup2(in[0], 0);
    ::dup2(out[1], 1);
    if (std::strchr(argv[0], '/') != nullptr) {
      ::execv(argv[0], argv.data());
    } else {
      ::execvp(argv[0], argv.data());
    }
    const int e = errno;
    (void)!::write(err[1], &e, sizeof e);
    ::_exit(127);
  }
  pid_ = pid;
  ::close(in[0]);
  ::close(out[1]);
  ::close(err[1]);
  to_child_ = in[1];
  from_child_ = out[0];
  int e = 0;
  const ssize_t n = ::read(err[0], &e, sizeof e);  // 0: exec succeeded (the pipe closed)
  ::close(err[0]);
  if (n == static_cast<ssize_t>(sizeof e)) {
    ::waitpid(pid_, nullptr, 0);
    pid_ = -1;
    stop();
    throw IoError("robocutd --sim: cannot start the simulated cell '" + exe_ +
                  "': " + errno_text(e) +
                  " (install robocut-sim beside robocutd, or name it with --sim-exe)");
  }
  try {
    cell_ = json::parse(read_line(o.start_timeout_s, "its ports"));
    if (!cell_.is_object() || !cell_.contains("rtde_port") || !cell_.contains("netft_port"))
      throw IoError("its first line is not the cell's description: " + cell_.dump());
  } catch (const std::exception& x) {
    stop();
    throw IoError("robocutd --sim: the simulated cell (" + exe_ + ") did not start: " + x.what() +
                  " (its error is on robocutd's standard error)");
  }
  spdlog::info("simulated cell: robocut-sim pid {} ({})", pid_, exe_);
}

SimChild::~SimChild() { stop(); }

std::string SimChild::read_line(double timeout_s, const char* what) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    if (const auto nl = buf_.find('\n'); nl != std::string::npos) {
      std::string line = buf_.substr(0, nl);
      buf_.erase(0, nl + 1);
      return line;
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                          until - std::chrono::steady_clock::now())
                          .count();
    if (left <= 0) {
      throw IoError("no answer (" + std::string(what) + ") within " + std::to_string(timeout_s) +
                    " s");
    }
    pollfd p{from_child_, POLLIN, 0};
    const int r = ::poll(&p, 1, static_cast<int>(left));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) continue;
    char b[4096];
    const ssize_t n = ::read(from_child_, b, sizeof b);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      int status = 0;
      std::string how = "closed its output";
      if (pid_ > 0 && ::waitpid(pid_, &status, WNOHANG) == pid_) {
        how = exit_text(status);
        pid_ = -1;
      }
      throw IoError("robocut-sim " + how);
    }
    buf_.append(b, static_cast<std::size_t>(n));
  }
}

json SimChild::request(const json& q) {
  if (to_child_ < 0) throw IoError("the simulated cell has stopped");
  const std::string line = q.dump() + "\n";
  std::size_t off = 0;
  while (off < line.size()) {
    const ssize_t n = ::write(to_child_, line.data() + off, line.size() - off);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw IoError("the simulated cell does not take requests: " + errno_text(errno));
    off += static_cast<std::size_t>(n);
  }
  const std::string reply = read_line(opt_.request_timeout_s, "a control reply");
  json j = json::parse(reply, nullptr, false);
  if (j.is_discarded() || !j.is_object())
    throw IoError("the simulated cell answered with something that is not JSON: " + reply);
  return j;
}

json SimChild::load_food(const std::string& food, std::uint64_t seed) {
  json r = request({{"cmd", "load_food"}, {"food", food}, {"seed", seed}});
  if (r.value("ok", false)) {
    cell_ = r;
    cell_.erase("ok");
  }
  return r;
}

void SimChild::apply_geometry(control::SequencerConfig& sc) const {
  const auto v3 = [&](const char* key, double out[3]) {
    const auto& a = cell_.at(key);
    for (int i = 0; i < 3; ++i) out[i] = a.at(static_cast<std::size_t>(i)).get<double>();
  };
  v3("start_edge_m", sc.start_edge_m);
  sc.board_z_m = cell_.at("board_z_m").get<double>();
  v3("edge_offset_fruit_m", sc.edge_offset_m[0]);
  v3("edge_offset_serrated_m", sc.edge_offset_m[1]);
}

void SimChild::stop() {
  if (to_child_ >= 0) {
    ::close(to_child_);  // end of input: the cell stops and exits
    to_child_ = -1;
  }
  if (pid_ > 0) {
    int status = 0;
    bool gone = false;
    for (int i = 0; i < 500 && !gone; ++i) {  // teardown, not a real-time path
      if (i == 200) ::kill(pid_, SIGTERM);
      if (i == 499) ::kill(pid_, SIGKILL);
      if (::waitpid(pid_, &status, i == 499 ? 0 : WNOHANG) == pid_) {
        gone = true;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (gone && !(WIFEXITED(status) && WEXITSTATUS(status) == 0))
      spdlog::warn("simulated cell: robocut-sim {}", exit_text(status));
    pid_ = -1;
  }
  if (from_child_ >= 0) {
    ::close(from_child_);
    from_child_ = -1;
  }
}

}  // namespace robocut::daemon
