// The daemon's driver of the control step (control::ControlStep): one object owned by the control
// thread (SCHED_FIFO 80). Each tick it hands the requests that arrived through two SPSC rings
// (command thread first, then the learner) to the step, runs it against the live I/O, and
// publishes what the rest of the daemon needs: a status snapshot, a log row (when recording), a
// black-box row and events.
//
// Thread contract: rt_tick() on the control thread only; submit()/poll_event()/status() and the
// black-box functions on the command thread; submit_learner()/poll_trial() on the learner thread.
// Nothing in rt_tick() allocates, locks, throws or formats.
#pragma once

#include <atomic>
#include <cstdint>
#include <vector>

#include "robocut/common/config.hpp"
#include "robocut/control/control_step.hpp"
#include "robocut/control/sequencer.hpp"
#include "robocut/ft/wrench_source.hpp"
#include "robocut/learn/agent.hpp"
#include "robocut/learn/metrics.hpp"
#include "robocut/learn/tuned_source.hpp"
#include "robocut/log/session_log.hpp"
#include "robocut/log/session_recorder.hpp"
#include "robocut/rt/latest_slot.hpp"
#include "robocut/rt/spsc_ring.hpp"

namespace robocut::daemon {

enum class RequestKind : std::uint8_t {
  kHome,
  kTrialCut,
  kCut,
  kSwitchKnife,
  kStop,
  kReset,
  kSetCell,
};

struct ControlRequest {
  RequestKind kind = RequestKind::kHome;
  std::uint64_t job = 0;
  double fz_n = 0, vs_mps = 0;  ///< set-points (trial cut, fixed cut policy)
  int count = 0;                ///< slices, or trial samples
  bool ppo = false;             ///< kCut: the PPO agent moves the set-points (from fz_n, vs_mps)
  bool tuned = false;      ///< kCut: per slice, the tuner's published point (from fz_n, vs_mps)
  bool learning = true;    ///< kCut with ppo: transitions go to the learner
  std::uint64_t seed = 1;  ///< kCut with ppo: the agent's action sampling
  double start_edge_m[3] = {};  ///< kSetCell: the edge's start above the food
  double board_z_m = 0;         ///< kSetCell: the board's top
};

enum class EventKind : std::uint8_t {
  kAccepted,       ///< the sequencer took the request
  kRefused,        ///< ... or refused it (not idle, fault latched, cause persists)
  kPhase,          ///< the phase changed
  kSliceFinished,  ///< slice stats in `slice_stats`
  kTrialFinished,  ///< samples went to the trial ring
  kFault,          ///< a fault latched; the black box is frozen until release_blackbox()
  kJobDone,        ///< the job's motion ended (idle, done or fault)
  kSliceMetrics,   ///< the paper's metrics of a slice that ended, in `metrics`
};

struct ControlEvent {
  EventKind kind = EventKind::kPhase;
  std::uint64_t job = 0;
  RequestKind request = RequestKind::kHome;
  common::Phase phase = common::Phase::kIdle;
  common::Fault fault = common::Fault::kNone;
  std::int32_t slice = -1;
  control::SliceStats slice_stats{};
  learn::SliceMetrics metrics{};  ///< kSliceMetrics
  std::uint64_t tuned_point = 0;  ///< kSliceFinished of a tuned cut: the id of the point cut
  common::TimeNs t_ns = 0;
  std::uint64_t tick = 0;  ///< the control tick that emitted it
};

/// A finished trial cut for the learner thread.
struct TrialRecord {
  std::uint64_t job = 0;
  common::Fault fault = common::Fault::kNone;  ///< kNone: complete
  control::TrialResult result;
};

/// Snapshot published every tick (latest-value slot).
struct Status {
  std::uint64_t ticks = 0;
  common::TimeNs now_ns = 0;
  common::Phase phase = common::Phase::kIdle;
  common::Fault fault = common::Fault::kNone;
  std::int32_t slice = -1, slices_done = 0, episode = 0;
  double fx_n = 0, fz_n = 0;
  double wrench[6] = {};  ///< all six measured components, task frame
  double tcp_m[3] = {};
  double q6_rad = 0;
  double sp_fz_n = 0, sp_vs_mps = 0;
  double cmd_vx_mps = 0, cmd_vz_mps = 0;
  std::uint32_t limits = 0;
  bool robot_connected = false;
  bool armed = false;  ///< the control step runs (the program reported in at start-up)
  bool robot_seen = false, ft_seen = false;
  std::int32_t safety_mode = 0, robot_mode = -1, program_state = 0;
  bool program_running = false;  ///< controller's program-running bit and our program's state
  std::uint64_t digital_in = 0;  ///< the controller's digital inputs (acknowledge button)
  std::uint64_t job = 0;
  std::uint64_t ft_samples = 0;
  std::uint64_t commands_sent = 0, send_failures = 0;
  std::uint64_t robot_read_misses = 0;  ///< ticks that reused the last good robot state
  double sensor_age_ms = 0, robot_age_ms = 0;
  double start_z_m = 0, board_z_m = 0;  ///< TCP heights of the start and the board (progress)
};

class ControlLoop {
 public:
  /// Allocates everything here (rings, black box, filters). `ft_rate_hz` is the F/T sample rate.
  ControlLoop(const common::Config& cfg, const control::SequencerConfig& sc, control::ControlIo& io,
              double ft_rate_hz);

  // ---- command thread
  /// Start running the control step: once the control program has reported in with this
  /// session's token (until then every tick streams the session's first stop). Call once.
  void arm() noexcept { armed_.store(true, std::memory_order_release); }
  [[nodiscard]] bool armed() const noexcept { return armed_.load(std::memory_order_acquire); }
  bool submit(const ControlRequest& r) noexcept { return from_command_.try_push(r); }
  bool poll_event(ControlEvent& e) noexcept { return events_.try_pop(e); }
  [[nodiscard]] Status status() const noexcept {
    Status s;
    while (slot_.read(s) < 0) {
      // lapped by the control thread 64 times in a row: try again (not an RT thread)
    }
    return s;
  }
  /// Heartbeat: advances with every tick (systemd watchdog feeds only while it moves).
  [[nodiscard]] std::uint64_t heartbeat() const noexcept {
    return ticks_.load(std::memory_order_acquire);
  }
  /// The rows of the black box in time order, while it is frozen after a fault; empty otherwise.
  [[nodiscard]] std::vector<log::LogRecord> blackbox() const;
  /// Let the control thread write the black box again.
  void release_blackbox() noexcept { frozen_.store(false, std::memory_order_release); }
  /// Session recording: rows go to `rec` from the next tick, times relative to `t0_ns`.
  void attach_recorder(log::SessionRecorder* rec, common::TimeNs t0_ns) noexcept {
    rec_t0_.store(t0_ns, std::memory_order_relaxed);
    rec_.store(rec, std::memory_order_release);
  }
  void detach_recorder() noexcept { rec_.store(nullptr, std::memory_order_release); }
  [[nodiscard]] std::uint64_t log_rows_dropped() const noexcept {
    return rows_dropped_.load(std::memory_order_relaxed);
  }

  // ---- learner thread
  bool submit_learner(const ControlRequest& r) noexcept { return from_learner_.try_push(r); }
  bool poll_trial(TrialRecord& t) noexcept { return trials_.try_pop(t); }

  // ---- learner thread: the tuner's hand-off (learn/tuned_source.hpp)
  learn::TunedSource& tuned_source() noexcept { return tuned_; }
  // ---- learner thread: the PPO agent's hand-off (learn/agent.hpp)
  learn::PolicyMailbox& policy_mailbox() noexcept { return mailbox_; }
  bool poll_agent(learn::AgentEvent& e) noexcept { return agent_events_.try_pop(e); }
  /// Read anywhere (relaxed atomics).
  [[nodiscard]] const learn::AgentStats& agent_stats() const noexcept { return agent_.stats(); }
  /// The agent is driving the running cut's set-points.
  [[nodiscard]] bool policy_active() const noexcept {
    return policy_active_.load(std::memory_order_relaxed);
  }

  // ---- control thread
  void rt_tick(common::TimeNs now_ns) noexcept;
  /// Zero velocity now: every exit path of the control thread calls this.
  void rt_safe_stop() noexcept;

  [[nodiscard]] const control::Sequencer& sequencer() const noexcept { return step_.sequencer(); }

 private:
  void rt_handle(const ControlRequest& r) noexcept;
  void rt_emit(EventKind k, common::TimeNs now, common::Fault f = common::Fault::kNone) noexcept;

  control::ControlIo& io_;
  control::ControlStep step_;
  control::Sequencer& seq_;  // step_'s
  rt::SpscRing<ControlRequest> from_command_{64};
  rt::SpscRing<ControlRequest> from_learner_{16};
  rt::SpscRing<ControlEvent> events_{1024};
  rt::SpscRing<TrialRecord> trials_{4};
  rt::LatestSlot<Status> slot_;
  // The PPO agent (one for the daemon's life, restarted per cut) and the reward meter every cut
  // is measured with.
  learn::PolicyMailbox mailbox_;
  rt::SpscRing<learn::AgentEvent> agent_events_{4096};
  learn::PolicyAgent agent_;
  learn::TunedSource tuned_;
  std::atomic<bool> policy_active_{false};
  learn::SliceMeter meter_;
  int random_init_episodes_;
  std::atomic<std::uint64_t> ticks_{0};
  std::atomic<bool> armed_{false};
  std::atomic<log::SessionRecorder*> rec_{nullptr};
  std::atomic<common::TimeNs> rec_t0_{0};
  std::atomic<std::uint64_t> rows_dropped_{0};
  // Black box: preallocated, overwritten every tick, frozen when a fault latches.
  std::vector<log::LogRecord> box_;
  std::size_t box_next_ = 0;
  std::atomic<std::size_t> box_count_{0};
  std::atomic<bool> frozen_{false};

  common::Phase last_phase_ = common::Phase::kIdle;
  std::uint64_t job_ = 0;
  RequestKind job_kind_ = RequestKind::kHome;
  bool job_active_ = false;
  bool job_started_ = false;
  std::uint64_t tick_ = 0;
};

}  // namespace robocut::daemon
