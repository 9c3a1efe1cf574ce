// The live driver of the control step (ControlLoop) against the simulated robot on a virtual
// clock: requests, events, recordings, the black box, and the faults the daemon must latch.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "robocut/daemon/control_loop.hpp"
#include "robocut/learn/trainer.hpp"
#include "robocut/sim/sensor.hpp"
#include "sim_io.hpp"

using namespace robocut;
using daemon::ControlEvent;
using daemon::ControlLoop;
using daemon::ControlRequest;
using daemon::EventKind;
using daemon::RequestKind;

namespace {

struct Rig {
  test::SimIo io;
  ControlLoop loop;
  std::vector<ControlEvent> events;
  std::size_t ticks = 0;
  explicit Rig(const std::string& food)
      : io(food), loop(test::config(), io.sequencer_config(), io, 1000.0) {
    // Start-up as the daemon does it: the loop streams its stop until the program reports in.
    for (int i = 0; i < 100 && !loop.status().program_running; ++i) tick();
    EXPECT_TRUE(loop.status().program_running);
    loop.arm();
  }

  void tick(double dt_s = 0.01) {
    io.advance(dt_s);
    loop.rt_tick(io.now_ns());
    ++ticks;
    ControlEvent e;
    while (loop.poll_event(e)) events.push_back(e);
  }
  /// Tick until an event of `kind` for `job` arrives; false after `max_s` simulated seconds.
  bool run_until(EventKind kind, std::uint64_t job, double max_s = 60) {
    const std::size_t from = events.size();
    for (int i = 0; i < static_cast<int>(max_s * 100); ++i) {
      tick();
      for (std::size_t k = from; k < events.size(); ++k)
        if (events[k].kind == kind && events[k].job == job) return true;
    }
    return false;
  }
  ControlRequest req(RequestKind k, std::uint64_t job, int count = 0, double fz = 0,
                     double vs = 0) {
    ControlRequest r;
    r.kind = k;
    r.job = job;
    r.count = count;
    r.fz_n = fz;
    r.vs_mps = vs;
    return r;
  }
  int count(EventKind k, std::uint64_t job) const {
    int n = 0;
    for (const auto& e : events) n += e.kind == k && e.job == job ? 1 : 0;
    return n;
  }
};

}  // namespace

TEST(ControlLoop, HomeThenTwoSlicesOfCucumberThroughTheRegisterMap) {
  Rig rig("cucumber");
  ASSERT_TRUE(rig.loop.submit(rig.req(RequestKind::kHome, 1)));
  ASSERT_TRUE(rig.run_until(EventKind::kJobDone, 1));
  EXPECT_EQ(rig.count(EventKind::kAccepted, 1), 1);
  ASSERT_TRUE(rig.loop.submit(rig.req(RequestKind::kCut, 2, 2, -30.0, 0.0)));
  ASSERT_TRUE(rig.run_until(EventKind::kJobDone, 2, 120));
  std::vector<control::SliceStats> slices;
  bool saw_cutting = false;
  for (const auto& e : rig.events) {
    if (e.job != 2) continue;
    if (e.kind == EventKind::kSliceFinished) slices.push_back(e.slice_stats);
    if (e.kind == EventKind::kPhase && e.phase == common::Phase::kCutting) saw_cutting = true;
    EXPECT_NE(e.kind, EventKind::kFault);
  }
  EXPECT_TRUE(saw_cutting);
  ASSERT_EQ(slices.size(), 2U);
  for (const auto& s : slices) {
    EXPECT_TRUE(s.cut);
    EXPECT_GT(s.time_s, 0.3);
    EXPECT_LT(s.time_s, 10.0);
    EXPECT_GT(s.peak_fz_n, 2.0);
  }
  const auto st = rig.loop.status();
  EXPECT_EQ(st.phase, common::Phase::kDone);
  EXPECT_EQ(st.slices_done, 2);
  EXPECT_EQ(st.fault, common::Fault::kNone);
  // Every tick sent one command package (the program's input watchdog is fed).
  EXPECT_EQ(st.commands_sent, st.ticks);
}

// On the arm the ticks are not 10 ms apart: the sequencer times the slice on its own clock, the
// meter sums the rows' intervals, and near the 20 s time-out the two can fall on either side of
// it. The meter took the outcome from its own sum, so a slice the sequencer ended at the time-out
// could be scored (and learnt from) as cut, without the penalty: seen through robocutd --sim,
// a stuck potato slice had R +0.024 in the daemon and -0.024 from its log.
TEST(ControlLoop, AStuckSliceIsScoredStuckWithItsPenaltyWhenTheTicksJitter) {
  Rig rig("potato");  // the fruit knife does not get through potato: stuck at the time-out
  ASSERT_TRUE(rig.loop.submit(rig.req(RequestKind::kCut, 1, 2, -30.0, 0.0)));
  // The sequencer starts the slice's clock at the contact tick and ends it on the first tick at
  // or past 20 s; the rows add the interval into the contact tick and lose the last one. 8 ms
  // into the contact and out of it, then 1998 of 10 ms and one of 12 ms (the simulated
  // controller cycles at 500 Hz: intervals are whole 2 ms): 20.000 s on the sequencer's clock,
  // 19.996 s of rows.
  const double timeout = test::config().safety.slice_timeout_s;
  const int ticks_at_10ms = static_cast<int>(std::lround((timeout - 0.020) / 0.01));
  int in_cut = -1;  // ticks since the contact tick (-1: not cutting)
  bool done = false;
  for (int i = 0; i < 8000 && !done; ++i) {
    const double dt = in_cut <= 0 ? 0.008 : (in_cut <= ticks_at_10ms ? 0.010 : 0.012);
    const std::size_t from = rig.events.size();
    rig.tick(dt);
    if (in_cut >= 0) ++in_cut;
    for (std::size_t k = from; k < rig.events.size(); ++k) {
      const auto& e = rig.events[k];
      if (e.kind == EventKind::kPhase && e.phase == common::Phase::kCutting) in_cut = 0;
      if (e.kind == EventKind::kSliceFinished) in_cut = -1;
      done = done || (e.kind == EventKind::kJobDone && e.job == 1);
    }
  }
  ASSERT_TRUE(done);
  const double penalty = test::config().reward.timeout_penalty;
  int stuck = 0, measured = 0;
  for (const auto& e : rig.events) {
    if (e.job != 1) continue;
    if (e.kind == EventKind::kSliceFinished) {
      stuck += e.slice_stats.cut ? 0 : 1;
      EXPECT_NEAR(e.slice_stats.time_s, timeout, 1e-9) << "the sequencer's clock";
    }
    if (e.kind == EventKind::kSliceMetrics) {
      ++measured;
      EXPECT_LT(e.metrics.time_s, timeout - 0.003) << "the rows' clock: the case in point";
      EXPECT_TRUE(e.metrics.timed_out)
          << "slice " << e.metrics.slice << ", rows measured " << e.metrics.time_s << " s";
      EXPECT_FALSE(e.metrics.cut);
      // The penalty is in the return: the steps' rewards add up to K_z depth - K_e energy.
      const auto& rw = test::config().reward;
      EXPECT_NEAR(e.metrics.return_sum,
                  rw.k_progress_per_m * e.metrics.depth_m - rw.k_energy_per_j * e.metrics.energy_j -
                      penalty,
                  1e-6);
    }
  }
  EXPECT_EQ(stuck, 2);
  EXPECT_EQ(measured, 2);
}

TEST(ControlLoop, EverySliceIsMeasuredWithThePapersMetricsUnderTheSliceEventsNumber) {
  Rig rig("cucumber");
  ASSERT_TRUE(rig.loop.submit(rig.req(RequestKind::kCut, 1, 2, -30.0, 0.0)));
  ASSERT_TRUE(rig.run_until(EventKind::kJobDone, 1, 120));
  std::vector<int> slice_numbers, metric_numbers;
  for (const auto& e : rig.events) {
    if (e.job != 1) continue;
    if (e.kind == EventKind::kSliceFinished) slice_numbers.push_back(e.slice - 1);
    if (e.kind == EventKind::kSliceMetrics) {
      metric_numbers.push_back(e.metrics.slice);
      EXPECT_TRUE(e.metrics.cut);
      EXPECT_GT(e.metrics.steps, 0);
      EXPECT_GT(e.metrics.ce, 0.0);
      EXPECT_NE(e.metrics.reward, 0.0);
    }
  }
  EXPECT_EQ(slice_numbers, (std::vector<int>{0, 1}));
  EXPECT_EQ(metric_numbers, slice_numbers);
}

TEST(ControlLoop, APpoCutsTransitionsCarryTheRewardTheSliceWasMeasuredWith) {
  Rig rig("cucumber");
  const common::Config cfg = test::config();
  learn::Ppo ppo(cfg.learn, cfg.reward.gamma);
  learn::Trainer trainer(cfg, ppo, rig.loop.policy_mailbox(), false);  // frozen: no updates
  trainer.publish_start();
  ControlRequest r = rig.req(RequestKind::kCut, 1, 1, -30.0, 0.0);
  r.ppo = true;
  r.learning = true;
  r.seed = 5;
  ASSERT_TRUE(rig.loop.submit(r));
  double reward_sum = 0;
  int steps = 0, slice_ends = 0;
  bool done = false;
  for (int i = 0; i < 4000 && !done; ++i) {
    rig.tick();
    learn::AgentEvent ae;
    while (rig.loop.poll_agent(ae)) {
      if (ae.kind == learn::AgentEvent::Kind::kStep) {
        reward_sum += ae.step.reward;
        ++steps;
      } else if (ae.slice_end) {
        ++slice_ends;
      }
      (void)trainer.consume(ae);
    }
    done = rig.count(EventKind::kJobDone, 1) > 0;
  }
  ASSERT_TRUE(done);
  EXPECT_FALSE(rig.loop.policy_active());  // the agent lets go at the job's end
  EXPECT_EQ(slice_ends, 1);
  EXPECT_EQ(trainer.updates(), 0);
  const ControlEvent* m = nullptr;
  for (const auto& e : rig.events)
    if (e.job == 1 && e.kind == EventKind::kSliceMetrics) m = &e;
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(steps, m->metrics.steps);
  EXPECT_NEAR(reward_sum, m->metrics.return_sum, 1e-9);
  // The agent moved the set-points: the random initial values of a model from scratch.
  EXPECT_GT(rig.loop.agent_stats().episodes.load(), 0);
}

TEST(ControlLoop, AMotionRequestWhileCuttingIsRefusedAndTheCutGoesOn) {
  Rig rig("cucumber");
  ASSERT_TRUE(rig.loop.submit(rig.req(RequestKind::kCut, 1, 1, -30.0, 0.0)));
  for (int i = 0; i < 300 && rig.loop.status().phase != common::Phase::kCutting; ++i) rig.tick();
  ASSERT_EQ(rig.loop.status().phase, common::Phase::kCutting);
  ASSERT_TRUE(rig.loop.submit(rig.req(RequestKind::kHome, 2)));
  rig.tick();
  EXPECT_EQ(rig.count(EventKind::kRefused, 2), 1);
  ASSERT_TRUE(rig.run_until(EventKind::kJobDone, 1, 60));
  EXPECT_EQ(rig.count(EventKind::kSliceFinished, 1), 1);
}

TEST(ControlLoop, StopLatchesOperatorStopAndFreezesTheBlackBoxInTimeOrder) {
  Rig rig("potato");
  ASSERT_TRUE(rig.loop.submit(rig.req(RequestKind::kCut, 1, 1, -30.0, 0.0)));
  for (int i = 0; i < 1000 && rig.loop.status().phase != common::Phase::kCutting; ++i) rig.tick();
  for (int i = 0; i < 100; ++i) rig.tick();  // a second into the slice
  ASSERT_EQ(rig.loop.status().phase, common::Phase::kCutting);
  ASSERT_TRUE(rig.loop.submit(rig.req(RequestKind::kStop, 9)));
  ASSERT_TRUE(rig.run_until(EventKind::kFault, 1, 1));
  const auto st = rig.loop.status();
  EXPECT_EQ(st.phase, common::Phase::kFault);
  EXPECT_EQ(st.fault, common::Fault::kOperatorStop);
  EXPECT_EQ(rig.io.last_command(), ur::regs::kCmdStop);
  EXPECT_EQ(rig.count(EventKind::kJobDone, 1), 1);  // the cut's job ended with the fault

  const auto box = rig.loop.blackbox();
  const auto rows = static_cast<std::size_t>(test::config().safety.blackbox_seconds * 100);
  ASSERT_EQ(box.size(), std::min(rows, rig.ticks));  // every tick until the fault, up to 5 s
  for (std::size_t i = 1; i < box.size(); ++i) EXPECT_GT(box[i].t_s, box[i - 1].t_s);
  EXPECT_EQ(box.back().phase, common::Phase::kFault);
  EXPECT_EQ(box.back().fault, common::Fault::kOperatorStop);
  EXPECT_EQ(box[box.size() - 2].phase, common::Phase::kCutting);
  // Frozen: more ticks do not change it until released.
  for (int i = 0; i < 10; ++i) rig.tick();
  EXPECT_EQ(rig.loop.blackbox().back().t_s, box.back().t_s);
  rig.loop.release_blackbox();
  EXPECT_TRUE(rig.loop.blackbox().empty());

  // The retract after the stop (the robot is healthy), then reset.
  for (int i = 0; i < 200; ++i) rig.tick();
  ASSERT_TRUE(rig.loop.submit(rig.req(RequestKind::kReset, 10)));
  rig.tick();
  EXPECT_EQ(rig.count(EventKind::kAccepted, 10), 1);
  EXPECT_EQ(rig.loop.status().phase, common::Phase::kIdle);
  EXPECT_EQ(rig.loop.status().fault, common::Fault::kNone);
}

TEST(ControlLoop, ASilentSensorLatchesSensorStaleWithinTheConfiguredAge) {
  Rig rig("potato");
  ASSERT_TRUE(rig.loop.submit(rig.req(RequestKind::kCut, 1, 1, -30.0, 0.0)));
  for (int i = 0; i < 1000 && rig.loop.status().phase != common::Phase::kCutting; ++i) rig.tick();
  for (int i = 0; i < 50; ++i) rig.tick();
  ASSERT_EQ(rig.loop.status().phase, common::Phase::kCutting);
  const common::TimeNs silent_at = rig.io.now_ns();
  rig.io.set_silent(true);
  ASSERT_TRUE(rig.run_until(EventKind::kFault, 1, 1));
  const auto st = rig.loop.status();
  EXPECT_EQ(st.fault, common::Fault::kSensorStale);
  const double after_ms = static_cast<double>(st.now_ns - silent_at) * 1e-6;
  const double age = test::config().safety.sensor_max_age_ms;
  EXPECT_GT(after_ms, age - 1);
  EXPECT_LE(after_ms, age + test::config().control.period_ms + 1);
  EXPECT_EQ(rig.io.last_command(), ur::regs::kCmdStop);
  // The knife stops: it goes no further down than the deceleration allows.
  const double z_fault = st.tcp_m[2];
  double z_min = z_fault;
  for (int i = 0; i < 100; ++i) {
    rig.tick();
    z_min = std::min(z_min, rig.loop.status().tcp_m[2]);
  }
  EXPECT_GT(z_min, z_fault - 0.002);
}

TEST(ControlLoop, AMissedRobotStateReadReusesTheLastGoodStateInsteadOfFaulting) {
  // The RTDE receive thread preempted mid-write makes the slot's bounded read fail now and then;
  // that is not stale data (the CI failure of stop 8 was one such miss latching robot_stale).
  Rig rig("cucumber");
  rig.io.set_robot_read_miss_every(3);
  ASSERT_TRUE(rig.loop.submit(rig.req(RequestKind::kCut, 1, 1, -30.0, 0.0)));
  ASSERT_TRUE(rig.run_until(EventKind::kJobDone, 1, 60));
  const auto st = rig.loop.status();
  EXPECT_EQ(st.fault, common::Fault::kNone);
  EXPECT_EQ(st.slices_done, 1);
  EXPECT_GE(st.robot_read_misses, rig.ticks / 3 - 1);
  EXPECT_LE(st.robot_read_misses, rig.ticks / 3 + 1);
}

TEST(ControlLoop, RobotStateThatStopsUpdatingLatchesRobotStaleAfterTheConfiguredAge) {
  Rig rig("cucumber");
  ASSERT_TRUE(rig.loop.submit(rig.req(RequestKind::kHome, 1)));
  for (int i = 0; i < 5; ++i) rig.tick();
  const common::TimeNs frozen_at = rig.io.now_ns();
  rig.io.set_robot_state_frozen(true);
  ASSERT_TRUE(rig.run_until(EventKind::kFault, 1, 2));
  const auto st = rig.loop.status();
  EXPECT_EQ(st.fault, common::Fault::kRobotStale);
  EXPECT_TRUE(st.robot_connected);
  const double after_ms = static_cast<double>(st.now_ns - frozen_at) * 1e-6;
  const double age = test::config().safety.robot_max_age_ms;
  EXPECT_GT(after_ms, age - 1);
  EXPECT_LE(after_ms, age + test::config().control.period_ms + 1);
  EXPECT_EQ(rig.io.last_command(), ur::regs::kCmdStop);
}

TEST(ControlLoop, AProgramStoppedByItsInputWatchdogLatchesProgramNotRunning) {
  // A control loop that stalls for more than 0.1 s: the controller's input watchdog (action
  // "stop") ends the program; the state register cannot say so, the status bits do.
  Rig rig("potato");
  ASSERT_TRUE(rig.loop.submit(rig.req(RequestKind::kCut, 1, 1, -30.0, 0.0)));
  for (int i = 0; i < 1000 && rig.loop.status().phase != common::Phase::kCutting; ++i) rig.tick();
  ASSERT_EQ(rig.loop.status().phase, common::Phase::kCutting);
  EXPECT_TRUE(rig.loop.status().program_running);
  rig.io.set_inputs_silent(true);
  rig.io.advance(0.2);  // the loop does not tick: 200 ms without an input package
  rig.io.set_inputs_silent(false);
  EXPECT_EQ(rig.io.robot().watchdog_stops(), 1U);
  ASSERT_TRUE(rig.run_until(EventKind::kFault, 1, 1));
  const auto st = rig.loop.status();
  EXPECT_EQ(st.fault, common::Fault::kProgramNotRunning);
  EXPECT_FALSE(st.program_running);
  // The arm is stopped by the controller; reset is refused until the program runs again.
  ASSERT_TRUE(rig.loop.submit(rig.req(RequestKind::kReset, 2)));
  for (int i = 0; i < 3; ++i) rig.tick();
  EXPECT_EQ(rig.loop.status().phase, common::Phase::kFault);
  rig.io.start_program();  // the daemon's recovery sends the program again
  for (int i = 0; i < 3; ++i) rig.tick();
  ASSERT_TRUE(rig.loop.submit(rig.req(RequestKind::kReset, 3)));
  for (int i = 0; i < 3; ++i) rig.tick();
  EXPECT_EQ(rig.loop.status().phase, common::Phase::kIdle);
  EXPECT_TRUE(rig.loop.status().program_running);
}

TEST(ControlLoop, ADroppedRobotConnectionLatchesConnectionLost) {
  Rig rig("cucumber");
  ASSERT_TRUE(rig.loop.submit(rig.req(RequestKind::kHome, 1)));
  for (int i = 0; i < 5; ++i) rig.tick();
  rig.io.set_connected(false);
  ASSERT_TRUE(rig.run_until(EventKind::kFault, 1, 1));
  EXPECT_EQ(rig.loop.status().fault, common::Fault::kConnectionLost);
  EXPECT_FALSE(rig.loop.status().robot_connected);
  // While the cause persists, reset is refused.
  ASSERT_TRUE(rig.loop.submit(rig.req(RequestKind::kReset, 2)));
  for (int i = 0; i < 3; ++i) rig.tick();
  EXPECT_EQ(rig.loop.status().phase, common::Phase::kFault);
  rig.io.set_connected(true);
  ASSERT_TRUE(rig.loop.submit(rig.req(RequestKind::kReset, 3)));
  for (int i = 0; i < 3; ++i) rig.tick();
  EXPECT_EQ(rig.loop.status().phase, common::Phase::kIdle);
}

TEST(ControlLoop, TrialCutSamplesReachTheLearnerRing) {
  Rig rig("carrot");
  ControlRequest r = rig.req(RequestKind::kTrialCut, 4, 200, -5.0, 0.0);
  ASSERT_TRUE(rig.loop.submit_learner(r));
  ASSERT_TRUE(rig.run_until(EventKind::kTrialFinished, 4, 60));
  daemon::TrialRecord t;
  ASSERT_TRUE(rig.loop.poll_trial(t));
  EXPECT_EQ(t.job, 4U);
  EXPECT_EQ(t.fault, common::Fault::kNone);
  ASSERT_EQ(t.result.samples, 200);
  // Pressing at -5 N: the middle of the trial reads about -5 N.
  double mean = 0;
  for (int i = 50; i < 150; ++i) mean += t.result.fz[static_cast<std::size_t>(i)] / 100;
  EXPECT_NEAR(mean, -5.0, 1.5);
}

TEST(ControlLoop, RecordingGetsOneRowPerTick) {
  Rig rig("cucumber");
  const std::string path = ::testing::TempDir() + "/control_loop_rec.csv";
  log::SessionRecorder rec(4096);
  rec.start(path, {{"food", "cucumber"}});
  rig.loop.attach_recorder(&rec, rig.io.now_ns());
  for (int i = 0; i < 150; ++i) rig.tick();
  rig.loop.detach_recorder();
  const auto st = rec.stop();
  EXPECT_EQ(st.rows_written, 150U);
  EXPECT_EQ(rig.loop.log_rows_dropped(), 0U);
  log::SessionLogReader rd(path);
  log::LogRecord r;
  int n = 0;
  double last = -1;
  while (rd.next(r)) {
    EXPECT_GT(r.t_s, last);
    last = r.t_s;
    ++n;
  }
  EXPECT_EQ(n, 150);
}

namespace {
/// Tick until `phase` with the arm (or the wrist) moving; then a stop: the control step sends it
/// at once, and within two 2 ms controller cycles the arm decelerates, then comes to rest.
void stop_preempts(Rig& rig, common::Phase phase, bool wrist) {
  auto moving = [&] {
    return wrist ? std::abs(rig.io.plant().arm().wrist_speed()) > 0.5
                 : rig.io.plant().arm().velocity().norm() > 0.02;
  };
  int i = 0;
  for (; i < 6000 && !(rig.loop.status().phase == phase && moving()); ++i) rig.tick();
  ASSERT_EQ(rig.loop.status().phase, phase) << common::phase_name(phase);
  ASSERT_TRUE(moving()) << common::phase_name(phase);
  const double v0 = rig.io.plant().arm().velocity().norm();
  const double q0 = rig.io.plant().arm().wrist();
  ASSERT_TRUE(rig.loop.submit(rig.req(RequestKind::kStop, 99)));
  rig.loop.rt_tick(rig.io.now_ns());  // the stop goes into the registers now
  EXPECT_EQ(rig.io.last_command(), ur::regs::kCmdStop);
  rig.io.advance(0.004);  // two controller cycles
  if (wrist) {
    const double q2 = rig.io.plant().arm().wrist();
    rig.io.advance(0.1);
    EXPECT_NEAR(rig.io.plant().arm().wrist(), q2, 1e-9) << "the wrist stopped";
    EXPECT_LT(std::abs(q2 - q0), 3 * 0.002 * 1.0 + 1e-9);
  } else {
    EXPECT_LT(rig.io.plant().arm().velocity().norm(), v0) << common::phase_name(phase);
    rig.io.advance(0.3);
    EXPECT_LT(rig.io.plant().arm().velocity().norm(), 1e-3) << common::phase_name(phase);
  }
  rig.tick();
  EXPECT_EQ(rig.loop.status().fault, common::Fault::kOperatorStop);
}
}  // namespace

TEST(ControlLoop, AStopHaltsTheArmWithinTwoCyclesInEveryMoveAndInTheKnifeSwitch) {
  {
    Rig rig("potato");
    ASSERT_TRUE(rig.loop.submit(rig.req(RequestKind::kHome, 1)));
    stop_preempts(rig, common::Phase::kHome, false);
  }
  {
    Rig rig("potato");
    ASSERT_TRUE(rig.loop.submit(rig.req(RequestKind::kCut, 1, 2, -30.0, 0.0)));
    stop_preempts(rig, common::Phase::kApproach, false);  // the move above the food
  }
  {
    Rig rig("cucumber");
    ASSERT_TRUE(rig.loop.submit(rig.req(RequestKind::kCut, 1, 2, -30.0, 0.0)));
    stop_preempts(rig, common::Phase::kRetract, false);
  }
  {
    Rig rig("cucumber");
    ASSERT_TRUE(rig.loop.submit(rig.req(RequestKind::kCut, 1, 2, -30.0, 0.0)));
    stop_preempts(rig, common::Phase::kAdvance, false);
  }
  {
    Rig rig("cucumber");
    ASSERT_TRUE(rig.loop.submit(rig.req(RequestKind::kSwitchKnife, 1)));
    stop_preempts(rig, common::Phase::kKnifeSwitch, true);
  }
}
