#include "robot_link.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <thread>

#include "robocut/common/clock.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"
#include "robocut/ur/command_map.hpp"
#include "robocut/ur/dashboard_client.hpp"
#include "robocut/ur/register_map.hpp"

namespace robocut::daemon {

RobotEndpoints RobotEndpoints::from_config(const common::Config& cfg) {
  return {cfg.robot.host, cfg.robot.rtde_port, cfg.robot.dashboard_port, cfg.robot.primary_port};
}

RobotLink::RobotLink(const common::Config& cfg, RobotEndpoints ep)
    : cfg_(cfg), ep_(std::move(ep)) {}
RobotLink::~RobotLink() { disconnect(); }

void RobotLink::check_robot() {
  script_path_ = common::config_relative(cfg_, cfg_.robot.control_script);
  std::string text;
  try {
    text = common::read_file(script_path_);
  } catch (const Error& e) {
    throw IoError(std::string("cannot read the control program: ") + e.what() +
                  " (robot.control_script in the configuration)");
  }
  token_ = ur::draw_session_token();
  script_ = ur::prepare_control_program(text, script_path_, token_, cfg_.control.stop_decel_mps2,
                                        cfg_.robot.watchdog_hz);
  ur::DashboardClient d(ep_.host, ep_.dashboard_port);
  try {
    d.connect();
    const auto mode = d.robot_mode();
    const auto safety = d.safety_status();
    spdlog::info("robot mode: {}; safety status: {}", ur::to_string(mode), ur::to_string(safety));
    if (!d.is_in_remote_control()) {
      throw RobotError(
          "the robot is in local control: switch the teach pendant to remote "
          "control (Settings > System > Remote Control) and restart robocutd");
    }
    if (mode != ur::RobotMode::kRunning) {
      throw RobotError(std::string("the robot is in mode ") + ur::to_string(mode) +
                       ", not RUNNING: power it on and release the brakes at the teach "
                       "pendant, then start robocutd");
    }
    if (safety != ur::SafetyStatus::kNormal && safety != ur::SafetyStatus::kReduced) {
      throw RobotError(std::string("the robot's safety status is ") + ur::to_string(safety) +
                       ": clear it at the cell (docs/operations.md, faults and recovery), then "
                       "start robocutd");
    }
  } catch (const IoError& e) {
    throw IoError(std::string("dashboard server ") + ep_.host + ":" +
                  std::to_string(ep_.dashboard_port) + ": " + e.what());
  }
}

void RobotLink::connect_rtde() {
  ur::RtdeClientOptions ro;
  ro.host = ep_.host;
  ro.port = ep_.rtde_port;
  ro.frequency_hz = cfg_.robot.rtde_frequency_hz;
  ro.read_timeout_ms = static_cast<int>(cfg_.robot.read_timeout_ms);
  ro.realtime_thread = true;
  ro.thread.priority = cfg_.threads.rtde.priority;
  ro.thread.cpu = cfg_.threads.rtde.cpu;
  ro.thread.policy = rt::parse_rt_policy(cfg_.threads.rt_policy);
  ro.session_token = token_;
  ro.stop_decel_mps2 = cfg_.control.stop_decel_mps2;
  rtde_ = std::make_unique<ur::RtdeClient>(ro);
  rtde_->connect();
  const auto* v = rtde_->controller_version();
  spdlog::info("RTDE connected to {}:{}: controller {}.{}.{}.{}, {} Hz", ep_.host, ep_.rtde_port,
               v[0], v[1], v[2], v[3], cfg_.robot.rtde_frequency_hz);
}

void RobotLink::upload_program(double timeout_s) {
  common::MonotonicClock clock;
  const auto t0 = clock.now_ns();
  const auto within = [&] { return common::ns_to_s(clock.now_ns() - t0) < timeout_s; };
  ur::RobotState rs;
  while (!(rtde_->rt_latest(rs) && rs.in_token == token_)) {
    if (!within()) {
      throw IoError("the controller did not take robocutd's stop and session token within " +
                    std::to_string(timeout_s) + " s (RTDE input registers 24-26 in use?)");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  if (!primary_) primary_ = std::make_unique<ur::PrimaryClient>(ep_.host, ep_.primary_port);
  if (!primary_->connected()) primary_->connect();
  primary_->upload(script_, "robocut_control", static_cast<int>(timeout_s * 1000));
  spdlog::info("control program started on {}:{} ({} bytes, session token {})", ep_.host,
               ep_.primary_port, script_.size(), token_);
  while (!(rtde_->rt_latest(rs) && ur::program_running(rs, token_))) {
    if (!within()) {
      throw RobotError(
          "the control program started but did not report in with this session's token "
          "within " +
          std::to_string(timeout_s) + " s (program state " +
          std::to_string(rs.out_int[ur::regs::kState - 24]) + ")");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

void RobotLink::poll_messages(const std::function<void(const std::string&)>& on_error) {
  if (primary_) {
    for (const auto& m : primary_->drain()) {
      const std::string text = ur::primary::describe(m);
      if (m.type == ur::primary::MessageType::kRuntimeException ||
          (m.type == ur::primary::MessageType::kErrorCode &&
           m.level >= ur::primary::kLevelViolation)) {
        spdlog::error("controller: {}", text);
        program_error_ = text;
        if (on_error) on_error(text);
      } else {
        spdlog::info("controller: {}", text);
      }
    }
  }
  if (rtde_) {
    rtde_->poll_messages([](const ur::TextMessage& m) {
      const char* lvl[] = {"exception", "error", "warning", "info"};
      spdlog::warn("controller (RTDE, {}): {} [{}]", lvl[m.level < 4 ? m.level : 3], m.text,
                   m.source);
    });
  }
}

void RobotLink::recover_protective_stop(const std::function<void(const std::string&)>& progress) {
  ur::DashboardClient d(ep_.host, ep_.dashboard_port);
  d.connect();
  ur::RecoveryOptions ro;
  ro.progress = progress;
  ro.resend_program = [this] { upload_program(); };
  common::MonotonicClock c;
  ur::recover_from_protective_stop(d, c, ro);
}

void RobotLink::disconnect() {
  if (rtde_) rtde_->disconnect();
  if (primary_) primary_->disconnect();
}

}  // namespace robocut::daemon
