// The control step, the same object in every driver: the daemon's control thread, lockstep
// simulation (training, evaluation, the tools) and the tests. Each tick it reads the robot (the
// last good feedback kept on a missed read), drains the F/T samples through the measurement path,
// runs the sequencer (safety first), and sends the command through the ControlIo.
//
// Until arm() it only streams the I/O's initial stop: at start-up the control program has not
// reported in, and "program not running" is then the expected order of things, not a fault.
//
// Thread contract: rt_tick() and every non-const member on the control thread; construction
// and arm() before it runs or from its owner with the thread's happens-before. RT-safe.
#pragma once

#include <cstdint>

#include "robocut/common/config.hpp"
#include "robocut/control/control_io.hpp"
#include "robocut/control/measurement.hpp"
#include "robocut/control/sensor_frame.hpp"
#include "robocut/control/sequencer.hpp"

namespace robocut::control {

struct StepOutput {
  SequencerOutput seq;             ///< phase, command, controller output, slice, events
  SequencerInput in;               ///< what the sequencer saw (logged)
  common::RobotFeedback robot{};   ///< the feedback used (the last good one)
  bool have_robot = false;         ///< any feedback yet
  double wrench[6] = {};           ///< measured, task frame
  double raw_wrench[6] = {};       ///< newest sample as the sensor sent it (sensor frame, untared)
  common::TimeNs ft_stamp_ns = 0;  ///< newest F/T sample
  std::uint32_t ft_status = 0;
  bool sent = false;  ///< the command went out
  bool armed = false;
  bool tare_requested = false;  ///< a tare started this tick
};

class ControlStep {
 public:
  /// `ft_rate_hz`: the F/T source's sample rate (the filter's design rate).
  ControlStep(const common::Config& cfg, const SequencerConfig& sc, double ft_rate_hz);

  void arm() noexcept { armed_ = true; }
  [[nodiscard]] bool armed() const noexcept { return armed_; }
  /// One control tick at `now_ns`. RT-safe.
  StepOutput rt_tick(common::TimeNs now_ns, ControlIo& io) noexcept;

  Sequencer& sequencer() noexcept { return seq_; }
  [[nodiscard]] const Sequencer& sequencer() const noexcept { return seq_; }
  Measurement& measurement() noexcept { return meas_; }
  [[nodiscard]] std::uint64_t ft_samples() const noexcept { return meas_.samples(); }
  [[nodiscard]] std::uint64_t robot_read_misses() const noexcept { return robot_misses_; }
  [[nodiscard]] std::uint64_t ticks() const noexcept { return tick_; }
  [[nodiscard]] std::uint64_t sent() const noexcept { return sent_; }
  [[nodiscard]] std::uint64_t send_failures() const noexcept { return send_fail_; }
  [[nodiscard]] double dt_s() const noexcept { return dt_; }

 private:
  Sequencer seq_;
  Measurement meas_;
  SensorMount mount_;
  SensorPoseCache pose_;
  double dt_;
  int tare_samples_;
  bool armed_ = false;
  bool robot_seen_ = false;
  common::RobotFeedback rs_{};
  std::uint64_t robot_misses_ = 0;
  common::TimeNs ft_stamp_ = 0;
  std::uint32_t ft_status_ = 0;
  double raw_[6] = {};
  common::Phase last_phase_ = common::Phase::kIdle;
  std::uint64_t tick_ = 0, sent_ = 0, send_fail_ = 0;
};

}  // namespace robocut::control
