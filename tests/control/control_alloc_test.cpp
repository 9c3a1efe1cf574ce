// The control step and the plant step allocate nothing over a whole simulated slice: checked by
// the RTSan runtime (every malloc, free, mutex lock or blocking call inside aborts the test).
#include <gtest/gtest.h>

#include "../sim/sim_fixture.hpp"
#include "../support/rtsan.hpp"
#include "robocut/control/cutting_controller.hpp"
#include "robocut/learn/metrics.hpp"
#include "robocut/sim/lockstep.hpp"

using namespace robocut;

TEST(ControlAlloc, ControllerStepAllocatesNothing) {
  control::CuttingController c(control::ControllerParams::from_config(test::config().control));
  c.reset(0, 0);
  double vz = 0;
  {
    test::RtSection rt;
    for (int i = 0; i < 10000; ++i)
      vz += c.rt_step({-20, 0.01}, {-5.0 - (i % 7), 0.001 * (i % 5)}, 0.01).vz_mps;
  }
  EXPECT_LT(vz, 0.0);
}

TEST(ControlAlloc, WholeLockstepSliceAllocatesNothingAfterSetUp) {
  for (auto [food, knife, fz, vs] : {std::tuple{"potato", sim::KnifeId::kSerrated, -30.0, 2.0},
                                     std::tuple{"bread", sim::KnifeId::kSerrated, -30.0, 2.0},
                                     std::tuple{"carrot", sim::KnifeId::kFruit, -15.0, 1.0}}) {
    sim::LockstepCell c(test::foods(), test::knives(), test::config(), food, 5, knife);
    control::SetPointSource src;
    src.fixed = {fz, vs * 0.01};
    ASSERT_TRUE(c.sequencer().request_cut(1, src));
    int ticks = 0, cutting = 0, slices = 0;
    control::SequencerOutput out;
    // The reward and metrics, measured on the same thread as the control step would.
    learn::SliceMeter meter(learn::RewardParams::from_config(test::config()));
    {
      test::RtSection rt;
      while (out.phase != common::Phase::kDone && out.phase != common::Phase::kFault &&
             ticks < 5000) {
        const auto& o = c.rt_tick();
        out = o.seq;
        slices += meter.rt_add(sim::log_record(o, c.time_s())) ? 1 : 0;
        cutting += out.phase == common::Phase::kCutting ? 1 : 0;
        ++ticks;
      }
    }
    EXPECT_EQ(out.phase, common::Phase::kDone) << food;
    EXPECT_GT(cutting, 100) << food;
    EXPECT_EQ(slices, 1) << food;
    EXPECT_GT(meter.last().energy_j, 0.0) << food;
  }
}

#include "robocut/common/random.hpp"
#include "robocut/knife/classifier.hpp"

TEST(ControlAlloc, KnifeModelDecisionAllocatesNothing) {
  // Unlike libsvm's svm_predict (which mallocs per call), the exported decision function is
  // RT-safe.
  common::Rng rng(3);
  std::vector<knife::Sample> train;
  for (int i = 0; i < 40; ++i) {
    knife::Sample s{"f", i, i % 2 == 0 ? 1 : -1, {}};
    for (int k = 0; k < 4; ++k) s.x.push_back(rng.normal() + (s.y > 0 ? 2.0 : 0.0));
    train.push_back(s);
  }
  const auto m = knife::train_model(train, knife::FeatureSpec{});
  const double x[4] = {1, 1, 1, 1};
  double d = 0;
  {
    test::RtSection rt;
    for (int i = 0; i < 1000; ++i) d += m.decision(x);
  }
  EXPECT_TRUE(std::isfinite(d));
}

#include "robocut/ur/register_map.hpp"
#include "robocut/ur/robot_state.hpp"

TEST(ControlAlloc, RtdeStateDecodingAndCommandEncodingAllocateNothing) {
  const std::string types = ur::default_output_types();
  const auto out = ur::Recipe::from_reply(ur::default_output_fields(), types, 1, false);
  const auto in = ur::Recipe::from_reply(
      ur::command_input_fields(),
      "INT32,INT32,INT32,DOUBLE,DOUBLE,DOUBLE,DOUBLE,DOUBLE,DOUBLE,DOUBLE,DOUBLE", 1, true);
  ur::StateDecoder dec(out);
  ur::CommandEncoder enc(in);
  std::vector<std::uint8_t> payload(out.bytes, 0);
  ur::RobotState s;
  const double p[8] = {0.01, 0, -0.02, 1, 0, 0, 0, 0};
  std::size_t bytes = 0;
  bool ok = true;
  {
    test::RtSection rt;
    for (int i = 0; i < 1000; ++i) {
      ok = ok && dec.rt_decode(payload, s);
      bytes += enc.rt_encode(ur::regs::kCmdSpeedL, i, 7, p).size();
    }
  }
  EXPECT_TRUE(ok);
  EXPECT_EQ(bytes, 1000U * (4 + 4 + 4 + 4 + 64));
}

#include "robocut/sim/lockstep_cell.hpp"

TEST(ControlAlloc, WholeSessionOfTheControlStepAllocatesNothing) {
  // Sequencer + safety + controller + plant over approach, three slices, retracts and advances.
  sim::LockstepCell c(test::foods(), test::knives(), test::config(), "cucumber", 3,
                      sim::KnifeId::kSerrated);
  control::SetPointSource src;
  src.fixed = {-30.0, 0.02};
  ASSERT_TRUE(c.sequencer().request_cut(3, src));
  control::SequencerOutput out;
  int ticks = 0;
  {
    test::RtSection rt;
    while (out.phase != common::Phase::kDone && out.phase != common::Phase::kFault &&
           ticks < 20000) {
      out = c.rt_tick().seq;
      ++ticks;
    }
  }
  EXPECT_EQ(out.phase, common::Phase::kDone);
  EXPECT_EQ(c.sequencer().slices_done(), 3);
}

#include "robocut/eval/ppo_training.hpp"
#include "robocut/learn/agent.hpp"
#include "robocut/learn/ppo.hpp"

// A whole learning session in lockstep: the control step with the PPO agent as its set-point
// source (actor inference, sampling, reward meter, transitions into the ring, weight adoption at
// episode starts) runs inside the RTSan section on every tick; the learner's update and the
// publication of new weights run outside it, between ticks, as on the learner thread.
TEST(ControlAlloc, APpoLearningSessionInLockstepAllocatesNothingOnTheControlPath) {
  const auto& cfg = test::config();
  sim::LockstepCell cell(test::foods(), test::knives(), cfg, "cucumber", 2, sim::KnifeId::kFruit);
  learn::Ppo ppo(cfg.learn, cfg.reward.gamma);
  learn::PolicyMailbox box(cfg.learn);
  box.publish_from(ppo);
  rt::SpscRing<learn::AgentEvent> ring(4096);
  learn::AgentOptions ao;
  learn::PolicyAgent agent(cfg, box, &ring, ao, cell.plant().food_top_z_m());
  ASSERT_TRUE(cell.sequencer().request_cut(3, agent.source({-30.0, 0.0})));
  learn::Episode ep;
  ep.steps.reserve(512);
  int updates = 0, ticks = 0;
  common::Phase ph = common::Phase::kIdle;
  while (ph != common::Phase::kDone && ph != common::Phase::kFault && ticks < 20000) {
    {
      test::RtSection rt;
      const auto& o = cell.rt_tick();
      agent.rt_on_row(sim::log_record(o, cell.time_s()));
      ph = o.seq.phase;
    }
    ++ticks;
    learn::AgentEvent e;
    while (ring.try_pop(e)) {
      if (e.kind == learn::AgentEvent::Kind::kStep) {
        ep.steps.push_back(e.step);
        continue;
      }
      ep.next_obs = e.next_obs;
      ep.terminal = e.terminal;
      if (!ep.steps.empty()) {
        ppo.update(ep);
        ++updates;
      }
      ep.steps.clear();
      box.publish_from(ppo);
    }
  }
  EXPECT_EQ(ph, common::Phase::kDone);
  EXPECT_EQ(cell.sequencer().slices_done(), 3);
  EXPECT_GE(updates, 3);
  EXPECT_GE(agent.stats().adopted.load(), 2);  // new weights taken at episode starts
  EXPECT_GT(agent.stats().steps.load(), 30);
}
