// The control loop against the simulated UR5e without sockets: the register writes go into the
// SimRobot (the same backend the RTDE server uses), its 2 ms cycles step the plant, and the
// outputs and sensor counts come back as RobotState and F/T samples on a virtual clock. advance()
// runs between ticks, outside any real-time section; the ControlIo calls do no allocation.
#pragma once

#include <array>
#include <string>

#include "../sim/sim_fixture.hpp"
#include "robocut/common/files.hpp"
#include "robocut/daemon/control_loop.hpp"
#include "robocut/sim/cell_geometry.hpp"
#include "robocut/sim/plant.hpp"
#include "robocut/sim/program_model.hpp"
#include "robocut/sim/sim_robot.hpp"
#include "robocut/ur/command_map.hpp"
#include "robocut/ur/register_map.hpp"
#include "robocut/ur/rtde_codec.hpp"

namespace robocut::test {

class SimIo final : public daemon::ControlIo {
 public:
  explicit SimIo(const std::string& food, std::uint64_t seed = 1)
      : plant_(foods(), knives(), sim::PlantConfig{}, seed), robot_([&]() -> sim::Plant& {
          plant_.load_food(food, seed, true);
          plant_.arm().set_wrist(0.0);
          plant_.place_edge_above_food(0.02);
          return plant_;
        }()) {
    start_program();
    advance(0.02);
  }

  /// Send the shipped control program with this I/O's session token (what the daemon's start-up
  /// and recovery do over the primary interface).
  void start_program() {
    const std::string why = robot_.request_program(shipped_program(token_));
    if (!why.empty()) throw std::runtime_error(why);
  }

  // ---- ControlIo (control thread side)
  bool rt_robot(ur::RobotState& s) noexcept override {
    if (!connected_ || !have_) return false;
    // A reader that found the slot mid-write (the RTDE receive thread preempted) gets nothing.
    if (miss_every_ > 0 && ++reads_ % static_cast<std::uint64_t>(miss_every_) == 0) return false;
    s = state_;
    return true;
  }
  [[nodiscard]] bool rt_robot_connected() const noexcept override { return connected_; }
  [[nodiscard]] std::int32_t session_token() const noexcept override { return token_; }
  bool rt_send(std::int32_t cmd, std::int32_t seq, const double p[8]) noexcept override {
    if (!connected_) return false;
    cmd_ = cmd;
    seq_ = seq;
    for (int i = 0; i < 8; ++i) params_[i] = p[i];
    ++sent_;
    return true;
  }
  bool rt_next_ft(ft::FtSample& s) noexcept override {
    if (head_ == tail_) return false;
    s = ring_[tail_ % ring_.size()];
    ++tail_;
    return true;
  }
  void rt_tare(int samples) noexcept override {
    tare_left_ = samples;
    tare_n_ = 0;
    for (double& v : tare_sum_) v = 0;
  }

  // ---- test side
  /// Run the robot for `dt` seconds of controller time (2 ms cycles).
  void advance(double dt) {
    const int cycles = static_cast<int>(dt / 0.002 + 0.5);
    for (int k = 0; k < cycles; ++k) {
      std::uint8_t b[8];
      const auto put_i = [&](const char* name, std::int32_t v) {
        ur::rtde::put_u32(b, static_cast<std::uint32_t>(v));
        robot_.input_value(name, b);
      };
      put_i("input_int_register_24", cmd_);
      put_i("input_int_register_25", seq_);
      put_i("input_int_register_26", sent_ > 0 ? token_ : 0);
      for (int i = 0; i < 8; ++i) {
        ur::rtde::put_f64(b, params_[i]);
        robot_.input_value("input_double_register_" + std::to_string(24 + i), b);
      }
      robot_.cycle(static_cast<double>(now_ns_) * 1e-9, connected_ && !inputs_silent_);
      now_ns_ += 2'000'000;
      std::array<std::int32_t, 6> c{};
      robot_.sensor_counts().read(c);
      for (int rep = 0; rep < 2 && !silent_; ++rep) {  // the sensor streams at 1 kHz
        ft::FtSample s;
        s.t_ns = now_ns_ - (1 - rep) * 1'000'000;
        for (int i = 0; i < 6; ++i) s.raw[i] = c[static_cast<std::size_t>(i)] * 1e-6;
        if (tare_left_ > 0) {
          for (int i = 0; i < 6; ++i) tare_sum_[static_cast<std::size_t>(i)] += s.raw[i];
          if (++tare_n_ == tare_left_) {
            for (int i = 0; i < 6; ++i)
              tare_[static_cast<std::size_t>(i)] = tare_sum_[static_cast<std::size_t>(i)] / tare_n_;
            tare_left_ = 0;
          }
        }
        for (int i = 0; i < 6; ++i) s.comp[i] = s.raw[i] - tare_[static_cast<std::size_t>(i)];
        ring_[head_ % ring_.size()] = s;
        ++head_;
        if (head_ - tail_ > ring_.size()) tail_ = head_ - ring_.size();
      }
    }
    if (!frozen_) read_state();
  }
  [[nodiscard]] common::TimeNs now_ns() const noexcept { return now_ns_; }
  void set_connected(bool on) noexcept { connected_ = on; }
  void set_silent(bool on) noexcept { silent_ = on; }
  /// The robot gets no input packages (a stalled control loop, as the controller sees it).
  void set_inputs_silent(bool on) noexcept { inputs_silent_ = on; }
  /// Every n-th robot read fails as a torn seqlock read does (0: never).
  void set_robot_read_miss_every(int n) noexcept { miss_every_ = n; }
  /// The robot keeps moving but no new state is published (a stalled receive thread).
  void set_robot_state_frozen(bool on) noexcept { frozen_ = on; }
  sim::SimRobot& robot() noexcept { return robot_; }
  sim::Plant& plant() noexcept { return plant_; }
  [[nodiscard]] std::uint64_t sent() const noexcept { return sent_; }
  [[nodiscard]] std::int32_t last_command() const noexcept { return cmd_; }
  [[nodiscard]] const double* last_params() const noexcept { return params_; }
  /// The sequencer configuration for this cell (start above the food, board height).
  [[nodiscard]] control::SequencerConfig sequencer_config() const {
    auto sc = control::SequencerConfig::from_config(config());
    sim::apply_cell_geometry(sim::geometry_of(robot_), sc);
    return sc;
  }

 private:
  void read_state() {
    std::uint8_t b[48];
    const auto vec = [&](const char* n, double* out) {
      robot_.output_value(n, b);
      for (int i = 0; i < 6; ++i) out[i] = ur::rtde::get_f64(b + 8 * i);
    };
    robot_.output_value("timestamp", b);
    state_.timestamp = ur::rtde::get_f64(b);
    vec("actual_TCP_pose", state_.tcp_pose);
    vec("actual_TCP_speed", state_.tcp_speed);
    vec("actual_q", state_.q);
    robot_.output_value("robot_mode", b);
    state_.robot_mode = static_cast<std::int32_t>(ur::rtde::get_u32(b));
    robot_.output_value("safety_mode", b);
    state_.safety_mode = static_cast<std::int32_t>(ur::rtde::get_u32(b));
    robot_.output_value("robot_status_bits", b);
    state_.robot_status_bits = ur::rtde::get_u32(b);
    robot_.output_value("runtime_state", b);
    state_.runtime_state = ur::rtde::get_u32(b);
    for (int i = 0; i < 4; ++i) {
      robot_.output_value(("output_int_register_" + std::to_string(24 + i)).c_str(), b);
      state_.out_int[i] = static_cast<std::int32_t>(ur::rtde::get_u32(b));
    }
    robot_.output_value("input_int_register_26", b);
    state_.in_token = static_cast<std::int32_t>(ur::rtde::get_u32(b));
    state_.received_ns = now_ns_;
    ++state_.packages;
    have_ = true;
  }

  sim::Plant plant_;
  sim::SimRobot robot_;
  ur::RobotState state_{};
  bool have_ = false;
  bool connected_ = true;
  bool silent_ = false;
  bool frozen_ = false;
  bool inputs_silent_ = false;
  int miss_every_ = 0;
  std::uint64_t reads_ = 0;
  common::TimeNs now_ns_ = 1'000'000'000;
  std::int32_t token_ = 1234567;
  std::int32_t cmd_ = 0, seq_ = 0;
  double params_[8] = {};
  std::uint64_t sent_ = 0;
  std::array<ft::FtSample, 64> ring_{};
  std::size_t head_ = 0, tail_ = 0;
  int tare_left_ = 0, tare_n_ = 0;
  std::array<double, 6> tare_sum_{}, tare_{};
};

}  // namespace robocut::test
