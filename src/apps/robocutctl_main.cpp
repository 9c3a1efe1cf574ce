// robocutctl: command-line client of robocutd's Unix-socket API (docs/operations.md).
//
// Exit codes (for scripts):
//   0  done
//   1  the daemon answered with an error (bad request, refused, I/O)
//   2  cannot reach the daemon (socket missing, connection refused, closed mid-request)
//   3  the motion ended in a fault (the knife was stopped; see `robocutctl status`, then `reset`)
//   4  permission denied (motion commands need root or the configured group)
//   5  busy (another motion holds the robot)
//   64 usage error
#include <grp.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "robocut/common/config.hpp"
#include "robocut/common/error.hpp"
#include "robocut/daemon/api.hpp"

using nlohmann::json;

namespace {

constexpr int kExitOk = 0;
constexpr int kExitError = 1;
constexpr int kExitUnreachable = 2;
constexpr int kExitFault = 3;
constexpr int kExitPermission = 4;
constexpr int kExitBusy = 5;
constexpr int kExitUsage = 64;

struct Unreachable {
  std::string what;
};

class Connection {
 public:
  explicit Connection(const std::string& path) {
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0) throw Unreachable{std::string("socket: ") + std::strerror(errno)};
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    if (path.size() >= sizeof a.sun_path) throw Unreachable{"socket path too long: " + path};
    std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {  // NOLINT
      const int e = errno;
      std::string hint;
      if (e == ENOENT || e == ECONNREFUSED)
        hint = " (is robocutd running? systemctl status robocutd; or pass --socket)";
      if (e == EACCES) {
        // The daemon gives the socket to its command group, whatever it is configured as.
        struct stat st {};
        std::string owner = "its group", name = "GROUP";
        if (::stat(path.c_str(), &st) == 0) {
          const struct group* g = ::getgrgid(st.st_gid);
          if (g != nullptr) name = g->gr_name;
          owner = g != nullptr ? "group '" + name + "'" : "group " + std::to_string(st.st_gid);
        }
        hint = " (the socket is for root and " + owner + ": add yourself to it, e.g. usermod -aG " +
               name + " $USER, then log in again)";
      }
      throw Unreachable{"cannot connect to " + path + ": " + std::strerror(e) + hint};
    }
  }
  ~Connection() {
    if (fd_ >= 0) ::close(fd_);
  }
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  void send(const json& j) {
    const std::string s = j.dump() + "\n";
    std::size_t off = 0;
    while (off < s.size()) {
      const ssize_t n = ::send(fd_, s.data() + off, s.size() - off, MSG_NOSIGNAL);
      if (n <= 0) throw Unreachable{std::string("send: ") + std::strerror(errno)};
      off += static_cast<std::size_t>(n);
    }
  }
  json read() {
    for (;;) {
      const auto nl = buf_.find('\n');
      if (nl != std::string::npos) {
        const std::string line = buf_.substr(0, nl);
        buf_.erase(0, nl + 1);
        try {
          return json::parse(line);
        } catch (const json::parse_error&) {
          throw Unreachable{"the daemon sent a line that is not JSON: " + line.substr(0, 200)};
        }
      }
      char b[4096];
      const ssize_t n = ::recv(fd_, b, sizeof b, 0);
      if (n == 0) throw Unreachable{"the daemon closed the connection"};
      if (n < 0) {
        if (errno == EINTR) continue;
        throw Unreachable{std::string("recv: ") + std::strerror(errno)};
      }
      buf_.append(b, static_cast<std::size_t>(n));
    }
  }

 private:
  int fd_ = -1;
  std::string buf_;
};

// "HH:MM:SS.mmm", local time.
std::string local_time_ms() {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  std::tm tm{};
  ::localtime_r(&ts.tv_sec, &tm);
  char b[32];
  std::snprintf(b, sizeof b, "%02d:%02d:%02d.%03ld", tm.tm_hour, tm.tm_min, tm.tm_sec,
                ts.tv_nsec / 1000000);
  return b;
}

// One event as a line of text ("" for progress, which only the bar shows): what `cut` prints
// under its bar and `watch` prints, one definition.
std::string event_text(const json& ev) {
  const std::string kind = ev.value("event", "");
  char b[512];
  b[0] = '\0';
  if (kind == "slice") {
    std::snprintf(b, sizeof b, "slice %d: %s in %.2f s, peak |Fz| %.1f N", ev.value("slice", 0) + 1,
                  ev.value("outcome", std::string()).c_str(), ev.value("time_s", 0.0),
                  ev.value("peak_fz_n", 0.0));
  } else if (kind == "metrics") {
    std::snprintf(b, sizeof b, "slice %d: R %.3f, %.3f J, CE %.3f (cm/s)/J, CR %.2f cm/s",
                  ev.value("slice", 0) + 1, ev.value("reward", 0.0), ev.value("energy_j", 0.0),
                  ev.value("ce", 0.0), ev.value("cr_cm_s", 0.0));
  } else if (kind == "episode") {
    int n =
        std::snprintf(b, sizeof b, "  episode %d of slice %d: %d steps, return %.3f, entropy %.2f",
                      ev.value("episode", 0), ev.value("slice", 0) + 1, ev.value("steps", 0),
                      ev.value("return", 0.0), ev.value("entropy", 0.0));
    if (ev.value("updated", false) && n > 0 && static_cast<std::size_t>(n) < sizeof b) {
      std::snprintf(b + n, sizeof b - static_cast<std::size_t>(n),
                    ", KL %.4f, losses %.3f/%.3f, update %.1f ms", ev.value("approx_kl", 0.0),
                    ev.value("policy_loss", 0.0), ev.value("value_loss", 0.0),
                    ev.value("update_ms", 0.0));
    }
  } else if (kind == "tuned") {
    int n = std::snprintf(b, sizeof b,
                          "  tuner: slice %d at (%.1f N, %.2f cm/s)%s: R %.3f, peak %.1f N",
                          ev.value("slice", 0) + 1, ev.value("fz_n", 0.0), ev.value("vs_cm_s", 0.0),
                          ev.value("recommended", false) ? " (recommended)" : "",
                          ev.value("reward", 0.0), ev.value("peak_fz_n", 0.0));
    if (ev.contains("next_fz_n") && n > 0 && static_cast<std::size_t>(n) < sizeof b) {
      std::snprintf(b + n, sizeof b - static_cast<std::size_t>(n), "; next (%.1f N, %.2f cm/s)%s",
                    ev.value("next_fz_n", 0.0), ev.value("next_vs_cm_s", 0.0),
                    ev.value("next_is_recommendation", false) ? ", its recommendation" : "");
    }
  } else if (kind == "fault") {
    std::snprintf(b, sizeof b, "FAULT %s: %s", ev.value("fault", std::string()).c_str(),
                  ev.value("description", std::string()).c_str());
    if (ev.contains("blackbox"))
      return b + std::string(" (black box ") + ev.value("blackbox", "") + ")";
  } else if (kind == "phase") {
    std::snprintf(b, sizeof b, "phase %s", ev.value("phase", std::string()).c_str());
  } else if (kind == "done") {
    const std::string f = ev.value("fault", std::string("none"));
    std::snprintf(b, sizeof b, "done%s%s", f == "none" ? "" : ", fault ",
                  f == "none" ? "" : f.c_str());
  } else if (kind == "trial") {
    std::snprintf(b, sizeof b, "trial cut finished");
  } else if (kind != "progress") {
    return kind;  // a kind this robocutctl does not know: at least its name (--json has it all)
  }
  return b;
}

struct Ui {
  bool json_out = false;
  bool tty = false;
  bool bar_drawn = false;

  void progress(const json& ev) {
    if (json_out) return;
    const std::string kind = ev.value("event", "");
    if (kind == "progress") {
      if (!tty) return;
      const int slices = ev.value("slices", 0);
      const int done = ev.value("slices_done", 0);
      const double depth = ev.value("depth", 0.0);
      const double frac = slices > 0 ? std::min(1.0, (done + depth) / slices) : depth;
      const int width = 30;
      const int filled = static_cast<int>(std::lround(frac * width));
      std::fprintf(stderr, "\r[%.*s%.*s] %3.0f%%  %-12s", filled, "##############################",
                   width - filled, "..............................", frac * 100,
                   ev.value("phase", std::string()).c_str());
      if (slices > 0) std::fprintf(stderr, " slice %d/%d", std::min(done + 1, slices), slices);
      std::fprintf(stderr, "  Fz %6.1f N ", ev.value("fz_n", 0.0));
      std::fflush(stderr);
      bar_drawn = true;
      return;
    }
    clear();
    if (kind == "phase" && tty) return;  // the bar shows the phase
    // Under a command: what it is doing; its own end is the reply, printed after.
    if (kind != "slice" && kind != "metrics" && kind != "episode" && kind != "tuned" &&
        kind != "fault" && kind != "phase")
      return;
    const std::string text = event_text(ev);
    if (!text.empty()) std::fprintf(stderr, "%s\n", text.c_str());
  }
  void clear() {
    if (bar_drawn) {
      std::fprintf(stderr, "\r%80s\r", "");
      bar_drawn = false;
    }
  }
};

int exit_code_for(const json& reply) {
  if (reply.value("ok", false)) return kExitOk;
  const std::string code = reply["error"].value("code", "");
  if (code == "fault") return kExitFault;
  if (code == "permission_denied") return kExitPermission;
  if (code == "busy") return kExitBusy;
  return kExitError;
}

void print_human(const std::string& cmd, const json& r) {
  if (!r.value("ok", false)) {
    std::fprintf(stderr, "robocutctl %s: %s: %s\n", cmd.c_str(),
                 r["error"].value("code", "").c_str(), r["error"].value("message", "").c_str());
    return;
  }
  const json& res = r["result"];
  if (cmd == "status") {
    std::printf("phase      %s%s\n", res.value("phase", "").c_str(),
                res.value("fault", "none") != "none"
                    ? ("  (fault " + res.value("fault", "") + ": robocutctl reset)").c_str()
                    : "");
    std::printf("mode       %s%s\n", res.value("mode", "").c_str(),
                res.contains("food") ? (", food " + res.value("food", "")).c_str() : "");
    std::printf("knife      %s (wrist 3 %.3f rad)\n", res.value("knife", "").c_str(),
                res.value("wrist3_rad", 0.0));
    std::printf("force      Fx %.2f N, Fz %.2f N\n", res["force_n"].value("fx", 0.0),
                res["force_n"].value("fz", 0.0));
    const auto& t = res["tcp_m"];
    std::printf("tcp        %.4f %.4f %.4f m\n", t[0].get<double>(), t[1].get<double>(),
                t[2].get<double>());
    const auto& rb = res["robot"];
    std::printf("robot      %s, mode %d, safety %d, %llu packages\n",
                rb.value("connected", false) ? "connected" : "DISCONNECTED",
                rb.value("robot_mode", -1), rb.value("safety_mode", 0), rb.value("packages", 0ULL));
    const auto& se = res["sensor"];
    std::printf("sensor     %.0f Hz, %llu samples, %llu lost, age %.1f ms\n",
                se.value("rate_hz", 0.0), se.value("samples", 0ULL), se.value("lost", 0ULL),
                se.value("age_ms", 0.0));
    if (se.contains("calibration")) {
      const auto& ca = se["calibration"];
      const std::string why =
          ca["error"].is_string()
              ? " (the sensor did not answer: " + ca["error"].get<std::string>() + ")"
              : "";
      std::printf("           %.6g counts/N, %.6g counts/N m, from the %s%s\n",
                  ca.value("counts_per_force", 0.0), ca.value("counts_per_torque", 0.0),
                  ca.value("source", "") == "device" ? "sensor" : "configuration", why.c_str());
    }
    const auto& lp = res["loop"];
    char wake[96] = "wake latency not measured yet";
    if (lp.value("latency_ticks", 0ULL) > 0)
      std::snprintf(wake, sizeof wake, "wake p50 %.0f us p99 %.0f us",
                    lp["wake_latency_us"].value("p50", 0.0),
                    lp["wake_latency_us"].value("p99", 0.0));
    std::printf("loop       %llu ticks at %.0f ms, %llu overruns, %s%s\n", lp.value("ticks", 0ULL),
                lp.value("period_ms", 0.0), lp.value("overruns", 0ULL), wake,
                lp.value("realtime", false) ? "" : " (not SCHED_FIFO)");
    std::printf("recording  %s\n",
                res["recording"].is_null() ? "no" : res["recording"].get<std::string>().c_str());
    if (!res["blackbox"].is_null())
      std::printf("black box  %s\n", res["blackbox"].get<std::string>().c_str());
    if (res.contains("policy")) {
      const auto& p = res["policy"];
      if (!p.value("loaded", false)) {
        std::printf("policy     no PPO model held%s\n",
                    p.contains("error") ? (" (" + p.value("error", "") + ")").c_str() : "");
      } else {
        std::printf(
            "policy     %s (%s knife, %lld episodes)%s, %lld updates, %lld saves\n",
            p.value("file", "").c_str(), p.value("knife", "").c_str(),
            p.value("trained_episodes", 0LL),
            p.value("active", false) ? (p.value("learning", false) ? " learning" : " frozen") : "",
            p.value("updates", 0LL), p.value("saves", 0LL));
        if (p["last_episode"].is_object()) {
          const auto& e = p["last_episode"];
          std::printf(
              "           last episode: return %.3f, entropy %.2f, KL %.4f, losses %.3f/%.3f, "
              "update %.1f ms\n",
              e.value("return", 0.0), e.value("entropy", 0.0), e.value("approx_kl", 0.0),
              e.value("policy_loss", 0.0), e.value("value_loss", 0.0), e.value("update_ms", 0.0));
        }
      }
    }
    return;
  }
  if (cmd == "cut" && res.contains("slices")) {
    std::printf(
        "| slice | outcome | time [s] | energy [J] | peak |Fz| [N] | peak |Fx| [N] | R | CE "
        "[(cm/s)/J] |\n"
        "|---|---|---|---|---|---|---|---|\n");
    for (const auto& s : res["slices"]) {
      std::printf("| %d | %s | %.2f | %.3f | %.1f | %.1f | %.3f | %.3f |\n",
                  s.value("slice", 0) + 1, s.value("outcome", "").c_str(), s.value("time_s", 0.0),
                  s.value("energy_j", 0.0), s.value("peak_fz_n", 0.0), s.value("peak_fx_n", 0.0),
                  s.value("reward", 0.0), s.value("ce", 0.0));
    }
    if (res.contains("episodes")) {
      int updated = 0;
      for (const auto& e : res["episodes"]) updated += e.value("updated", false) ? 1 : 0;
      std::printf("policy: PPO, %zu episodes, %d updates; model %s\n", res["episodes"].size(),
                  updated,
                  res["model"].value("saved_to", json()).is_string()
                      ? ("saved to " + res["model"]["saved_to"].get<std::string>()).c_str()
                      : "not saved (frozen)");
    }
    if (res.contains("recommendation")) {
      const auto& b = res["recommendation"];
      std::printf(
          "policy: tuned, %d slices chosen by the tuner; recommendation (%.1f N, %.2f "
          "cm/s), predicted R %.3f\n",
          res.value("tune_slices", 0), b.value("fz_n", 0.0), b.value("vs_cm_s", 0.0),
          b.value("predicted_reward", 0.0));
    }
    if (res.contains("note")) std::fprintf(stderr, "note: %s\n", res.value("note", "").c_str());
    if (res.contains("log") && res["log"].is_object())
      std::printf("log: %s\n", res["log"].value("path", "").c_str());
    return;
  }
  if (cmd == "select-knife") {
    std::printf("features [");
    bool first = true;
    for (const auto& v : res["features"]) {
      std::printf("%s%.3f", first ? "" : ", ", v.get<double>());
      first = false;
    }
    std::printf("] -> decision %+.3f (margin %.3f) -> %s knife%s\n", res.value("decision", 0.0),
                res.value("margin", 0.0), res.value("knife", "").c_str(),
                res.value("switched", false) ? " (switched)" : " (already down)");
    if (res.contains("dataset"))
      std::printf("trial cuts appended to %s (rep %d)\n", res.value("dataset", "").c_str(),
                  res.value("dataset_rep", 0));
    if (res.contains("log") && res["log"].is_object())
      std::printf("log: %s\n", res["log"].value("path", "").c_str());
    return;
  }
  if (cmd == "trial-cut") {
    std::printf(
        "trial cut at Fz~ %.1f N, Vs~ %.2f cm/s: %d samples, mean Fx %.3f N, mean Fz "
        "%.3f N\n",
        res.value("fz_n", 0.0), res.value("vs_cm_s", 0.0), res.value("samples", 0),
        res.value("fx_mean_n", 0.0), res.value("fz_mean_n", 0.0));
    return;
  }
  if (cmd == "version") {
    std::printf("robocutd %s, API %d, controller %s, config %s\n",
                res.value("robocutd", "").c_str(), res.value("api", 0),
                res["controller"].dump().c_str(), res.value("config", "").c_str());
    return;
  }
  if (cmd == "reset" && res.contains("steps")) {
    for (const auto& s : res["steps"]) std::printf("  %s\n", s.get<std::string>().c_str());
    std::printf("fault cleared\n");
    return;
  }
  if (cmd == "record-stop") {
    std::printf("%s: %llu rows\n", res.value("path", "").c_str(), res.value("rows", 0ULL));
    return;
  }
  if (cmd == "save-model") {
    std::printf("%s knife model written to %s (%llu bytes)\n", res.value("knife", "").c_str(),
                res.value("path", "").c_str(), res.value("bytes", 0ULL));
    return;
  }
  if (cmd == "record-start") {
    std::printf("recording to %s\n", res.value("path", "").c_str());
    return;
  }
  std::printf("%s: ok\n", cmd.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"robocutctl: command the robocutd daemon over its Unix socket"};
  app.require_subcommand(1);
  // The global options (--json, --socket, --config) before or after the subcommand, as in
  // systemctl or ip: a subcommand hands the options it does not know to the top level.
  app.fallthrough();
  std::string socket_path = "/run/robocut/robocutd.sock";
  if (const char* env = std::getenv("ROBOCUT_SOCKET")) socket_path = env;
  Ui ui;
  app.add_option("-s,--socket", socket_path,
                 "robocutd's command socket (default /run/robocut/robocutd.sock, or "
                 "$ROBOCUT_SOCKET)")
      ->option_text("PATH");
  std::string config_path;
  app.add_option("-c,--config", config_path,
                 "Take the socket from this robocut.toml (paths.socket) unless --socket is given")
      ->option_text("FILE");
  app.add_flag("--json", ui.json_out, "Print the daemon's reply as JSON");
  app.footer(
      "Exit codes: 0 done, 1 error reply, 2 daemon unreachable, 3 fault during the motion, "
      "4 permission denied, 5 busy, 64 usage.");

  json req;
  bool no_wait = false, no_record = false;
  std::optional<double> fz, vs;
  int slices = 3, samples = 200;
  std::string dataset, food, label, fault, path;
  std::uint64_t seed = 1;

  auto* status = app.add_subcommand("status", "Phase, fault, knife, forces, robot, sensor, loop");
  auto* version = app.add_subcommand("version", "Daemon, API and controller versions");
  auto* watch = app.add_subcommand(
      "watch",
      "Print events (phases, slices, metrics, episodes, faults) until ^C; --json: as JSON lines");
  auto* home = app.add_subcommand("home", "Move above the first slice position");
  auto* trial = app.add_subcommand("trial-cut", "One trial cut with the knife that is down");
  trial->add_option("--fz", fz, "Target force Fz~ [N], pressing down is negative (default -5)");
  trial->add_option("--vs", vs, "Sawing speed Vs~ [cm/s] (default 0)");
  trial->add_option("--samples", samples, "Samples before the cut is halted")
      ->capture_default_str();
  auto* select = app.add_subcommand(
      "select-knife", "Two trial cuts, SVM on the learner thread, switch knife if needed");
  select->add_option("--dataset", dataset,
                     "Append the trial features to this dataset in paths.model_dir (needs "
                     "--food and --label)");
  select->add_option("--food", food, "Food name for the dataset row");
  select->add_option("--label", label, "True class for the dataset row: fruit or serrated")
      ->check(CLI::IsMember({"fruit", "serrated"}));
  auto* sw = app.add_subcommand("switch-knife", "Turn wrist 3 by 180 degrees: the other knife");
  auto* cut = app.add_subcommand(
      "cut", "Cut slices: the paper's fixed policy, or the PPO policy tuning the set-points");
  cut->add_option("-n,--slices", slices, "Number of slices")->capture_default_str();
  cut->add_option("--fz", fz, "Target force Fz~ [N] (default -30)");
  cut->add_option("--vs", vs,
                  "Sawing speed Vs~ [cm/s] (default: 0 with the fruit knife, 2 with the serrated)");
  std::string policy = "fixed", model;
  bool frozen = false;
  cut->add_option("--policy", policy,
                  "fixed: constant set-points; ppo: the PPO agent moves them, learning between "
                  "episodes; tuned: constant per slice, chosen between slices by the few-trial "
                  "tuner (the last 3 at its recommendation)")
      ->check(CLI::IsMember({"fixed", "ppo", "tuned"}))
      ->capture_default_str();
  auto* model_opt = cut->add_option(
      "--model", model,
      "--policy ppo: start from this model file (default: the model held, or the knife's "
      "pre-trained one)");
  model_opt->check(CLI::ExistingFile);
  auto* frozen_opt =
      cut->add_flag("--frozen", frozen, "--policy ppo: run the policy without learning");
  std::optional<int> tune_slices;
  std::optional<double> peak_bound;
  auto* tune_opt = cut->add_option("--tune-slices", tune_slices,
                                   "--policy tuned: slices the tuner chooses (default: all but "
                                   "the last 3)");
  tune_opt->check(CLI::Range(1, 100));
  auto* bound_opt = cut->add_option(
      "--peak-bound", peak_bound,
      "--policy tuned: safe mode, only points whose predicted peak |Fz| stays under this [N]");
  bound_opt->check(CLI::Range(2.0, 200.0));
  auto* save = app.add_subcommand(
      "save-model", "Write the PPO model the daemon holds to a file in paths.model_dir");
  save->add_option("file", path, "File name inside paths.model_dir (e.g. tomato.model)")
      ->required();
  for (auto* s : {home, trial, select, sw, cut})
    s->add_flag("--no-wait", no_wait, "Return once the daemon accepted the request");
  for (auto* s : {trial, select, cut})
    s->add_flag("--no-record", no_record, "Do not write a session log");
  for (auto* s : {trial, cut})
    s->add_option("--food", food, "Food name for the session log's header (live mode)");
  auto* stop = app.add_subcommand("stop", "Immediate safe stop (latches operator_stop)");
  auto* reset = app.add_subcommand(
      "reset",
      "Clear a latched fault once its cause is gone (reconnects RTDE, sends the control program "
      "again; each safety state has its own rule, see docs/operations.md)");
  bool pstop_ack = false;
  reset->add_flag("--protective-stop", pstop_ack,
                  "Also unlock a protective stop: only as root, after a person has inspected the "
                  "cell (or configure safety.protective_stop_ack = \"digital_input\")");
  auto* rstart = app.add_subcommand("record-start", "Record every control tick to a session log");
  rstart->add_option("--name", path, "File name inside the log directory (default generated)");
  auto* rstop = app.add_subcommand("record-stop", "Stop the manual recording");
  auto* load = app.add_subcommand("load-food", "robocutd --sim only: put another food in the vise");
  load->add_option("food", food, "Food id (foods.toml)")->required();
  load->add_option("--seed", seed, "Sample seed")->capture_default_str();
  auto* sfault = app.add_subcommand("sim-fault", "robocutd --sim only: inject a fault");
  sfault
      ->add_option("fault", fault,
                   "what to inject: the sensor stream stops/resumes, RTDE drops, the control "
                   "thread stops/resumes ticking (the systemd watchdog is then no longer fed), "
                   "the controller's safety states and their clearing at the cell (protective, "
                   "safeguard, reduced, emergency stop, safety fault), the acknowledge button, "
                   "local/remote control, a sideways push on the blade")
      ->required()
      ->check(CLI::IsMember([] {
        std::vector<std::string> v;
        for (const auto& e : robocut::daemon::kSimFaults) v.emplace_back(e.name);
        return v;
      }()));
  std::optional<double> sfault_force;
  sfault
      ->add_option("--force", sfault_force, "lateral_push: the push on the blade [N] (default 100)")
      ->check(CLI::Range(-1000.0, 1000.0));
  auto* shut = app.add_subcommand("shutdown", "Stop the daemon (safe stop first)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? kExitOk : kExitUsage;
  }
  ui.tty = ::isatty(STDERR_FILENO) == 1;
  if (!config_path.empty() && app.count("--socket") == 0) {
    try {
      socket_path = robocut::common::load_config(config_path).paths.socket;
    } catch (const robocut::Error& e) {
      std::fprintf(stderr, "robocutctl: %s\n", e.what());
      return kExitUsage;
    }
  }

  std::string name;
  auto motion = [&](const char* c) { req = {{"cmd", c}, {"wait", !no_wait}}; };
  if (status->parsed()) {
    name = "status";
    req = {{"cmd", "status"}};
  } else if (version->parsed()) {
    name = "version";
    req = {{"cmd", "version"}};
  } else if (watch->parsed()) {
    name = "watch";
    req = {{"cmd", "subscribe"}};
  } else if (home->parsed()) {
    name = "home";
    motion("home");
  } else if (trial->parsed()) {
    name = "trial-cut";
    motion("trial_cut");
    req["samples"] = samples;
    if (fz) req["fz_n"] = *fz;
    if (vs) req["vs_cm_s"] = *vs;
    req["record"] = !no_record;
    if (!food.empty()) req["food"] = food;
  } else if (select->parsed()) {
    name = "select-knife";
    motion("select_knife");
    req["record"] = !no_record;
    if (!dataset.empty()) req["dataset"] = dataset;
    if (!food.empty()) req["food"] = food;
    if (!label.empty()) req["label"] = label;
  } else if (sw->parsed()) {
    name = "switch-knife";
    motion("switch_knife");
  } else if (cut->parsed()) {
    name = "cut";
    motion("cut");
    req["slices"] = slices;
    req["policy"] = policy;
    if ((model_opt->count() > 0 || frozen_opt->count() > 0) && policy != "ppo") {
      std::fprintf(stderr, "robocutctl cut: --model and --frozen need --policy ppo\n");
      return kExitUsage;
    }
    if ((tune_opt->count() > 0 || bound_opt->count() > 0) && policy != "tuned") {
      std::fprintf(stderr, "robocutctl cut: --tune-slices and --peak-bound need --policy tuned\n");
      return kExitUsage;
    }
    if (tune_slices) req["tune_slices"] = *tune_slices;
    if (peak_bound) req["peak_bound_n"] = *peak_bound;
    if (!model.empty()) req["model"] = std::filesystem::absolute(model).string();
    if (frozen) req["frozen"] = true;
    if (fz) req["fz_n"] = *fz;
    if (vs) req["vs_cm_s"] = *vs;
    req["record"] = !no_record;
    if (!food.empty()) req["food"] = food;
  } else if (stop->parsed()) {
    name = "stop";
    req = {{"cmd", "stop"}};
  } else if (reset->parsed()) {
    name = "reset";
    req = {{"cmd", "reset"}};
    if (pstop_ack) req["protective_stop"] = true;
  } else if (rstart->parsed()) {
    name = "record-start";
    req = {{"cmd", "record_start"}};
    if (!path.empty()) req["path"] = path;
  } else if (rstop->parsed()) {
    name = "record-stop";
    req = {{"cmd", "record_stop"}};
  } else if (load->parsed()) {
    name = "load-food";
    req = {{"cmd", "load_food"}, {"food", food}, {"seed", seed}};
  } else if (sfault->parsed()) {
    name = "sim-fault";
    req = {{"cmd", "sim_fault"}, {"fault", fault}};
    if (sfault_force) req["force_n"] = *sfault_force;
  } else if (save->parsed()) {
    name = "save-model";
    req = {{"cmd", "save_model"}, {"path", path}};
  } else if (shut->parsed()) {
    name = "shutdown";
    req = {{"cmd", "shutdown"}};
  }

  try {
    Connection c(socket_path);
    c.send(req);
    for (;;) {
      json line = c.read();
      if (line.contains("event")) {
        if (name == "watch") {
          // --json: the events as the daemon sends them, one per line; otherwise as text, with
          // the local time and the job (progress only shows under a cut's bar).
          if (ui.json_out) {
            std::cout << line.dump() << std::endl;
          } else if (const std::string text = event_text(line); !text.empty()) {
            std::cout << local_time_ms() << "  job " << line.value("job", 0) << "  " << text
                      << std::endl;
          }
        } else {
          ui.progress(line);
        }
        continue;
      }
      ui.clear();
      if (name == "watch") {
        if (!line.value("ok", false)) {
          print_human(name, line);
          return exit_code_for(line);
        }
        continue;  // subscribed: events follow until ^C
      }
      if (ui.json_out) {
        std::cout << line.dump(2) << '\n';
      } else {
        print_human(name, line);
      }
      return exit_code_for(line);
    }
  } catch (const Unreachable& u) {
    ui.clear();
    std::fprintf(stderr, "robocutctl: %s\n", u.what.c_str());
    return kExitUnreachable;
  }
}
