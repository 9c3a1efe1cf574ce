#include "telemetry.hpp"

#include <arpa/inet.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>

#include <nlohmann/json.hpp>

#include "robocut/common/clock.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/phase.hpp"

namespace robocut::daemon {

Telemetry::Telemetry(const common::TelemetryConfig& cfg, const ControlLoop& loop)
    : cfg_(cfg), loop_(loop) {
  dst_.sin_family = AF_INET;
  dst_.sin_port = htons(static_cast<std::uint16_t>(cfg.udp_port));
  if (::inet_pton(AF_INET, cfg.udp_host.c_str(), &dst_.sin_addr) != 1)
    throw ConfigError("telemetry.udp_host = \"" + cfg.udp_host + "\": not an IPv4 address");
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd_ < 0) throw IoError(std::string("telemetry socket: ") + std::strerror(errno));
}

Telemetry::~Telemetry() {
  stop();
  if (fd_ >= 0) ::close(fd_);
}

std::string Telemetry::target() const {
  return cfg_.udp_host + ":" + std::to_string(cfg_.udp_port);
}

void Telemetry::start() {
  if (running_.exchange(true)) return;
  th_ = std::thread([this] { run(); });
}

void Telemetry::stop() {
  running_ = false;
  if (th_.joinable()) th_.join();
}

std::string Telemetry::datagram(const Status& s, std::uint64_t seq, double wall_s, double t_s) {
  // Flat keys: PlotJuggler names each series by its key.
  const nlohmann::json j{{"timestamp", wall_s},
                         {"t_s", t_s},
                         {"seq", seq},
                         {"tick", s.ticks},
                         {"phase", common::phase_name(s.phase)},
                         {"fault", common::fault_name(s.fault)},
                         {"slice", s.slice},
                         {"slices_done", s.slices_done},
                         {"episode", s.episode},
                         {"fx_n", s.wrench[0]},
                         {"fy_n", s.wrench[1]},
                         {"fz_n", s.wrench[2]},
                         {"tx_nm", s.wrench[3]},
                         {"ty_nm", s.wrench[4]},
                         {"tz_nm", s.wrench[5]},
                         {"tcp_x_m", s.tcp_m[0]},
                         {"tcp_y_m", s.tcp_m[1]},
                         {"tcp_z_m", s.tcp_m[2]},
                         {"wrist3_rad", s.q6_rad},
                         {"target_fz_n", s.sp_fz_n},
                         {"target_vs_cm_s", s.sp_vs_mps * 100},
                         {"cmd_vx_mps", s.cmd_vx_mps},
                         {"cmd_vz_mps", s.cmd_vz_mps},
                         {"limits", s.limits},
                         {"sensor_age_ms", s.sensor_age_ms},
                         {"robot_age_ms", s.robot_age_ms}};
  return j.dump();
}

void Telemetry::run() {
  common::MonotonicClock clock;
  const auto period = static_cast<common::TimeNs>(1e9 / cfg_.rate_hz);
  const common::TimeNs t0 = clock.now_ns();
  common::TimeNs next = t0;
  std::uint64_t seq = 0;
  while (running_.load()) {
    next += period;
    const common::TimeNs now = clock.now_ns();
    if (next < now) next = now;  // late (a stall): do not send a burst to catch up
    // Sleep in slices so that stop() never waits a long period out.
    for (common::TimeNs n = now; n < next && running_.load(); n = clock.now_ns())
      clock.sleep_until(std::min(next, n + 50 * common::kNsPerMs));
    if (!running_.load()) break;
    const Status s = loop_.status();
    const double wall =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    const std::string d = datagram(s, ++seq, wall, static_cast<double>(clock.now_ns() - t0) * 1e-9);
    const ssize_t n = ::sendto(fd_, d.data(), d.size(), MSG_DONTWAIT,
                               reinterpret_cast<const sockaddr*>(&dst_), sizeof dst_);
    if (n == static_cast<ssize_t>(d.size())) {
      sent_.fetch_add(1, std::memory_order_relaxed);
    } else {
      failed_.fetch_add(1, std::memory_order_relaxed);
    }
  }
}

}  // namespace robocut::daemon
