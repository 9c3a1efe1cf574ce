// ControlLoop::rt_tick allocates nothing over a whole slice with a recording attached: checked by
// the RTSan runtime (the simulated robot advances outside the real-time section).
#include <gtest/gtest.h>

#include <optional>

#include "../support/rtsan.hpp"
#include "robocut/daemon/control_loop.hpp"
#include "robocut/learn/trainer.hpp"
#include "sim_io.hpp"

using namespace robocut;

namespace {

/// Tick until the simulated controller reports the program running (start-up streams the first
/// stop until it does), then arm. `checked`: the start-up ticks run in a real-time section too.
void start_and_arm(daemon::ControlLoop& loop, test::SimIo& io, bool checked) {
  for (int i = 0; i < 100 && !loop.status().program_running; ++i) {
    io.advance(0.01);
    std::optional<test::RtSection> rt;  // the tick inside a real-time section when checked
    if (checked) rt.emplace();
    loop.rt_tick(io.now_ns());
  }
  ASSERT_TRUE(loop.status().program_running);
  loop.arm();
}

/// A cut of `count` slices at -30 N, job 1.
daemon::ControlRequest cut_request(int count) {
  daemon::ControlRequest r;
  r.kind = daemon::RequestKind::kCut;
  r.job = 1;
  r.count = count;
  r.fz_n = -30;
  return r;
}

}  // namespace

TEST(ControlLoopAlloc, AWholeSliceWithRecordingAllocatesNothingOnTheControlThread) {
  test::SimIo io("potato");
  daemon::ControlLoop loop(test::config(), io.sequencer_config(), io, 1000.0);
  // Start-up (streaming the first stop until the program reports in) is checked too.
  ASSERT_NO_FATAL_FAILURE(start_and_arm(loop, io, true));
  log::SessionRecorder rec(8192);
  rec.start(::testing::TempDir() + "/control_loop_alloc.csv", {{"food", "potato"}});
  loop.attach_recorder(&rec, io.now_ns());
  daemon::ControlRequest r = cut_request(1);
  r.vs_mps = 0.02;
  ASSERT_TRUE(loop.submit(r));
  bool done = false;
  int slices = 0, ticks = 0;
  for (; ticks < 4000 && !done; ++ticks) {
    io.advance(0.01);
    {
      test::RtSection rt;
      loop.rt_tick(io.now_ns());
    }
    daemon::ControlEvent e;
    while (loop.poll_event(e)) {
      if (e.kind == daemon::EventKind::kSliceFinished) ++slices;
      if (e.kind == daemon::EventKind::kJobDone) done = true;
    }
  }
  loop.detach_recorder();
  const auto st = rec.stop();
  EXPECT_TRUE(done);
  EXPECT_EQ(slices, 1);
  EXPECT_EQ(st.rows_written, static_cast<std::uint64_t>(ticks));
}

TEST(ControlLoopAlloc,
     APpoCutWithTheLearnerUpdatingBetweenTicksAllocatesNothingOnTheControlThread) {
  test::SimIo io("cucumber");
  const common::Config cfg = test::config();
  daemon::ControlLoop loop(cfg, io.sequencer_config(), io, 1000.0);
  ASSERT_NO_FATAL_FAILURE(start_and_arm(loop, io, false));
  // The learner's side as the daemon's learner thread runs it, here between the ticks.
  learn::Ppo ppo(cfg.learn, cfg.reward.gamma);
  learn::Trainer trainer(cfg, ppo, loop.policy_mailbox(), true);
  trainer.publish_start();
  daemon::ControlRequest r = cut_request(1);
  r.ppo = true;
  r.seed = 3;
  ASSERT_TRUE(loop.submit(r));
  bool done = false;
  int episodes = 0, metrics = 0;
  for (int ticks = 0; ticks < 4000 && !done; ++ticks) {
    io.advance(0.01);
    {
      test::RtSection rt;
      loop.rt_tick(io.now_ns());
    }
    learn::AgentEvent ae;
    while (loop.poll_agent(ae))
      if (trainer.consume(ae)) ++episodes;
    daemon::ControlEvent e;
    while (loop.poll_event(e)) {
      if (e.kind == daemon::EventKind::kSliceMetrics) ++metrics;
      if (e.kind == daemon::EventKind::kJobDone) done = true;
    }
  }
  EXPECT_TRUE(done);
  EXPECT_EQ(metrics, 1);
  EXPECT_GE(episodes, 1);
  EXPECT_EQ(trainer.updates(), episodes);  // every episode of a clean slice was trained on
  EXPECT_GT(loop.agent_stats().adopted.load(), 0);
  EXPECT_EQ(loop.agent_stats().dropped.load(), 0);
}

TEST(ControlLoopAlloc, ATunedCutTakingPublishedPointsAllocatesNothingOnTheControlThread) {
  test::SimIo io("cheese");
  const common::Config cfg = test::config();
  daemon::ControlLoop loop(cfg, io.sequencer_config(), io, 1000.0);
  ASSERT_NO_FATAL_FAILURE(start_and_arm(loop, io, false));
  daemon::ControlRequest r = cut_request(2);
  r.tuned = true;
  ASSERT_TRUE(loop.submit(r));
  bool done = false;
  std::vector<std::uint64_t> points;
  for (int ticks = 0; ticks < 8000 && !done; ++ticks) {
    io.advance(0.01);
    {
      test::RtSection rt;
      loop.rt_tick(io.now_ns());
    }
    daemon::ControlEvent e;
    while (loop.poll_event(e)) {
      if (e.kind == daemon::EventKind::kSliceFinished) {
        points.push_back(e.tuned_point);
        loop.tuned_source().publish({-12.0, 1.5, 7});  // the learner's next point
      }
      if (e.kind == daemon::EventKind::kJobDone) done = true;
    }
  }
  EXPECT_TRUE(done);
  // The first slice at the start (id 0), the second at the point published after it.
  EXPECT_EQ(points, (std::vector<std::uint64_t>{0, 7}));
}
