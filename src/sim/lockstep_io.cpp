#include "robocut/sim/lockstep_io.hpp"

#include <map>
#include <mutex>
#include <stdexcept>

#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"
#include "robocut/sim/cell_geometry.hpp"
#include "robocut/sim/program_model.hpp"

namespace robocut::sim {

LockstepIo::LockstepIo(const FoodLibrary& foods, const KnifeLibrary& knives,
                       const common::Config& cfg, const std::string& food,
                       const LockstepOptions& opt)
    : plant_(foods, knives, opt.plant, opt.seed),
      robot_([&]() -> Plant& {
        plant_.load_food(food, opt.seed, opt.randomise);
        plant_.arm().set_wrist(opt.knife == KnifeId::kFruit ? 0.0 : M_PI);
        plant_.place_edge_above_food(opt.start_gap_m);
        return plant_;
      }()),
      token_(static_cast<std::int32_t>((opt.seed * 2654435761ULL) % 2000000000ULL) + 1),
      stop_decel_(cfg.control.stop_decel_mps2),
      watchdog_hz_(cfg.robot.watchdog_hz) {
  reg_ = ur::stop_registers(stop_decel_);
  seq_ = ur::regs::own_stop_seq(0);
  robot_.set_publish_counts(false);  // no Net F/T server reads them here
  start_program();
  advance(0.01);
}

void LockstepIo::start_program() {
  // The shipped program is read and compiled once per process, stop deceleration and watchdog (a
  // slice builds a cell, and the regex-based compile was a fifth of a short slice's cost); only the
  // session token differs between cells, and the model carries it as a value.
  static std::mutex mu;
  static std::map<std::pair<double, double>, ProgramModel> compiled;
  ProgramModel model;
  {
    const std::lock_guard<std::mutex> lock(mu);
    const std::pair<double, double> key(stop_decel_, watchdog_hz_);
    auto it = compiled.find(key);
    if (it == compiled.end()) {
      const std::string path = firmware_path("robocut_control.script");
      const auto p = parse_program(ur::prepare_control_program(common::read_file(path), path,
                                                               token_, stop_decel_, watchdog_hz_));
      if (!p.complete || p.error) {
        throw FormatError(path + ": the control program does not compile: " +
                          (p.error ? p.error->text : std::string("its end is missing")));
      }
      it = compiled.emplace(key, p.model).first;
    }
    model = it->second;
  }
  model.token = token_;
  if (const std::string why = robot_.request_program(model); !why.empty())
    throw UsageError("the simulated controller cannot start the program: " + why);
}

control::SequencerConfig LockstepIo::sequencer_config(const common::Config& cfg) const {
  auto sc = control::SequencerConfig::from_config(cfg);
  apply_cell_geometry(geometry_of(plant_), sc);
  return sc;
}

bool LockstepIo::rt_robot(common::RobotFeedback& f) noexcept {
  if (!connected_ || !have_) return false;
  // A reader that found the slot mid-write (the RTDE receive thread preempted) gets nothing.
  if (miss_every_ > 0 && ++reads_ % static_cast<std::uint64_t>(miss_every_) == 0) return false;
  f = ur::feedback_of(state_, token_, seq_);
  return true;
}

bool LockstepIo::rt_command(const common::MotionCommand& c) noexcept {
  if (c.kind != common::MotionCommand::kNone) {
    reg_ = ur::to_registers(c);
    if (c.kind != common::MotionCommand::kSpeedL) seq_ = c.seq;
  }
  if (!connected_) return false;
  written_ = true;
  ++sent_;
  return true;
}

bool LockstepIo::rt_safe_stop(double decel) noexcept {
  reg_ = ur::stop_registers(decel);
  seq_ = ur::regs::own_stop_seq(seq_);
  if (!connected_) return false;
  written_ = true;
  ++sent_;
  return true;
}

bool LockstepIo::rt_next_ft(ft::FtSample& s) noexcept {
  if (head_ == tail_) return false;
  s = ring_[tail_ % ring_.size()];
  ++tail_;
  return true;
}

void LockstepIo::advance(double dt) noexcept {
  const int cycles = static_cast<int>(dt / 0.002 + 0.5);
  for (int k = 0; k < cycles; ++k) {
    const bool inputs = connected_ && !inputs_silent_ && written_;
    if (inputs) robot_.write_command(reg_.cmd, seq_, token_, reg_.p);
    robot_.cycle(static_cast<double>(now_ns_) * 1e-9, inputs);
    now_ns_ += 2'000'000;
    // The sensor streams at 1 kHz: the two physics steps of this cycle.
    if (const double q6 = plant_.arm().wrist(); q6 != r_q6_) {
      r_q6_ = q6;
      r_bs_ = tool_rotation(q6);
    }
    for (int rep = 0; rep < 2 && !silent_; ++rep) {
      ft::FtSample s;
      s.t_ns = now_ns_ - (1 - rep) * 1'000'000;
      s.sequence = ++ft_seq_;
      s.set_raw(robot_.step_reading(rep));
      if (!cond_.rt_condition(s.raw, &r_bs_, s.comp)) continue;
      ring_[head_ % ring_.size()] = s;
      ++head_;
      if (head_ - tail_ > ring_.size()) tail_ = head_ - ring_.size();
    }
  }
  if (!frozen_) read_state();
}

void LockstepIo::read_state() noexcept {
  robot_.fill_state(state_);
  state_.received_ns = now_ns_;
  have_ = true;
}

}  // namespace robocut::sim
