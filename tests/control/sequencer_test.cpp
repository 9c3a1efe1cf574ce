// The control step (sequencer + safety + controller) against the plant in lockstep.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "../sim/sim_fixture.hpp"
#include "robocut/knife/features.hpp"
#include "robocut/learn/metrics.hpp"
#include "robocut/sim/lockstep.hpp"
#include "robocut/sim/lockstep_cell.hpp"

using namespace robocut;
using common::Fault;
using common::Phase;

namespace {
sim::LockstepCell cell(const std::string& food, sim::KnifeId k = sim::KnifeId::kFruit,
                       const common::Config& cfg = test::config()) {
  return sim::LockstepCell(test::foods(), test::knives(), cfg, food, 3, k);
}
}  // namespace

TEST(Sequencer, ItsDefaultConfigurationIsWhatAnEmptyRobocutTomlGives) {
  // One source for the defaults ([cell], [control], [safety]): a sequencer built without a
  // configuration moves, approaches and times out as one built from an empty robocut.toml.
  EXPECT_EQ(control::SequencerConfig{}, control::SequencerConfig::from_config(common::Config{}));
  common::Config changed;
  changed.cell.retract_m = 0.05;
  EXPECT_NE(control::SequencerConfig{}, control::SequencerConfig::from_config(changed));
  // The wait for the approach's tare follows the tare's length and the filter: 500 samples at
  // 1 kHz and 1 / 30 Hz, one tick more for the request: 55 ticks of 10 ms.
  common::Config long_tare;
  long_tare.sensor.tare_samples = 500;
  EXPECT_EQ(control::SequencerConfig::from_config(long_tare).tare_settle_ticks, 55);
  EXPECT_DOUBLE_EQ(control::SequencerConfig{}.start_edge_m[1],
                   common::Config{}.cell.start_edge_m[1]);
}

// Without a gravity model (the shipped configuration until robocut-ft-calib has been run) the
// zero is the tare's: turning wrist 3 by 180 degrees turns the mount's weight in the sensor frame
// and the idle reading moved by twice it (+10 N for the simulated 0.51 kg mount) until the next
// approach tared again. The switch now ends with a tare, in free air and at rest.
TEST(Sequencer, AKnifeSwitchEndsWithATareSoTheIdleForceReadsZeroWithoutAGravityModel) {
  auto c = cell("cucumber");
  ASSERT_TRUE(c.sequencer().request_home());
  ASSERT_EQ(c.run_until_settled(20).phase, Phase::kIdle);
  for (int i = 0; i < 50; ++i) c.rt_tick();
  EXPECT_LT(std::abs(c.rt_tick().wrench[2]), 0.5) << "at home, tared by the approach";
  ASSERT_TRUE(c.sequencer().request_switch_knife());
  bool tared = false;
  control::StepOutput o;
  for (int i = 0; i < 2000 && !(tared && o.seq.phase == Phase::kIdle); ++i) {
    o = c.rt_tick();
    tared = tared || o.tare_requested;
  }
  ASSERT_TRUE(tared) << "the switch did not tare";
  ASSERT_EQ(o.seq.phase, Phase::kIdle);
  EXPECT_EQ(c.plant().knife_down(), sim::KnifeId::kSerrated);
  // Time for the tare's sensor.tare_samples (50 ms at 1 kHz) and the filter: 0.5 s.
  for (int i = 0; i < 50; ++i) c.rt_tick();
  EXPECT_LT(std::abs(c.rt_tick().wrench[2]), 0.5) << "after the switch";
}

TEST(Sequencer, HomeTrialCutKnifeSwitchAndThreeSlices) {
  auto c = cell("cucumber");
  ASSERT_TRUE(c.sequencer().request_home());
  auto out = c.run_until_settled(20);
  EXPECT_EQ(out.phase, Phase::kIdle);

  // Trial cut: halted after 200 samples, then retracted.
  ASSERT_TRUE(c.sequencer().request_trial_cut({-10.0, 0.005}, 200));
  out = c.run_until_settled(30);
  EXPECT_EQ(out.phase, Phase::kIdle);
  ASSERT_EQ(c.sequencer().trial().samples, 200);
  std::vector<double> fx(c.sequencer().trial().fx.begin(), c.sequencer().trial().fx.begin() + 200);
  std::vector<double> fz(c.sequencer().trial().fz.begin(), c.sequencer().trial().fz.begin() + 200);
  const auto feat = knife::trial_features(fx, fz, knife::FeatureSpec{});
  EXPECT_LT(feat.fz_n, -1.0);   // it touched and pressed
  EXPECT_GT(feat.fz_n, -10.5);  // cucumber: cutting below the target

  // Knife switch: wrist 3 by pi, confirmed by the joint angle.
  ASSERT_TRUE(c.sequencer().request_switch_knife());
  out = c.run_until_settled(20);
  EXPECT_EQ(out.phase, Phase::kIdle);
  EXPECT_EQ(c.plant().knife_down(), sim::KnifeId::kSerrated);

  // Three slices with the serrated fixed policy, each on a fresh cross-section (the trial cut
  // used the first one): comparable times, not a fast second pass through an existing crack.
  control::SetPointSource src;
  src.fixed = {-30.0, 0.02};
  ASSERT_TRUE(c.sequencer().request_cut(3, src));
  int finished = 0;
  int cut = 0;
  const double y0 = c.plant().arm().position().y();
  for (int i = 0; i < 20000; ++i) {
    out = c.rt_tick().seq;
    if (out.slice_finished) {
      ++finished;
      cut += c.sequencer().last_slice().cut ? 1 : 0;
      EXPECT_LT(c.sequencer().last_slice().time_s, 10.0);
      EXPECT_GT(c.sequencer().last_slice().time_s, 1.0);
      EXPECT_GT(c.sequencer().last_slice().energy_j, 0.0);
      EXPECT_LE(c.sequencer().last_slice().peak_fz_n, 60.0);  // below the safety limit
    }
    if (out.phase == Phase::kDone || out.phase == Phase::kFault) break;
  }
  EXPECT_EQ(out.phase, Phase::kDone);
  EXPECT_EQ(finished, 3);
  EXPECT_EQ(cut, 3);
  // 1 cm past the trial cut's cross-section, then two advances of 1 cm.
  EXPECT_NEAR(c.plant().arm().position().y() - y0, 0.03, 1e-6);
}

// Every approach tares (the control step requests it as the phase turns to approach), and the
// descent's contact baseline must come after that tare has settled. After an advance the descent
// starts at once; until 2026-12-25 it kept the first slice's baseline and looked for contact
// while the tare was still averaging, so the zero error the sensor had gathered since the last
// tare read as contact in the air (robocutd --sim: a cheese slice began 30 mm above the food and
// counted 2.4 s of air as cutting). Here the sensor's zero moves by -0.8 N over every slice.
TEST(Sequencer, TheDescentAfterAnAdvanceLooksForContactOnlyAfterTheApproachsTare) {
  control::SequencerConfig sc;
  sc.board_z_m = 0.0;
  sc.start_edge_m[0] = 0.0;
  sc.start_edge_m[1] = 0.0;
  sc.start_edge_m[2] = 0.05;
  sc.edge_offset_m[0][0] = sc.edge_offset_m[0][1] = 0.0;
  sc.edge_offset_m[0][2] = -0.2;
  ASSERT_EQ(sc.tare_settle_ticks, 10);
  control::SafetyLimits lim;
  lim.workspace_min_m[2] = -0.002;
  control::Sequencer seq(sc, control::ControllerParams::from_config(test::config().control), lim,
                         0.01);
  constexpr double kTop = 0.03;  // the food's top (edge height)
  constexpr int kTareTicks = 6;  // 50 samples at 1 kHz and the filter: the zero after 6 ticks
  double zero_error = 0;         // what the sensor reads in free air, untared
  int tare_left = -1;
  control::SequencerInput in;
  in.motion_done = true;
  in.tcp_m[2] = 0.30;
  double t = 1.0;
  common::Phase last = common::Phase::kIdle;
  std::vector<double> contact_edge_z;
  const auto tick = [&] {
    const double edge_z = in.tcp_m[2] + sc.edge_offset_m[0][2];
    double food = edge_z < kTop ? -2.0 : 0.0;           // the food pushes back below its top
    if (edge_z <= sc.board_z_m + 0.0005) food = -30.0;  // pressing on the board
    in.fz_n = zero_error + food;
    in.now_ns = static_cast<common::TimeNs>((t += 0.01) * 1e9);
    in.safety.sensor_stamp_ns = in.safety.robot_stamp_ns = in.now_ns;
    const auto out = seq.rt_tick(in);
    if (out.cmd.kind == common::MotionCommand::kMoveL) {
      for (int i = 0; i < 3; ++i) in.tcp_m[i] = out.cmd.target_m[i];  // moves finish at once
    } else if (out.cmd.kind == common::MotionCommand::kSpeedL) {
      for (int i = 0; i < 3; ++i) in.tcp_m[i] += out.cmd.v_mps[i] * 0.01;
    }
    if (out.phase == common::Phase::kCutting) zero_error -= 0.8 / 300;  // drifts while cutting
    if (out.phase == common::Phase::kApproach && last != common::Phase::kApproach) {
      tare_left = kTareTicks;  // ControlStep: a tare at the start of every approach
    }
    if (tare_left > 0 && --tare_left == 0) zero_error = 0;
    if (out.phase == common::Phase::kCutting && last == common::Phase::kApproach) {
      contact_edge_z.push_back(in.tcp_m[2] + sc.edge_offset_m[0][2]);
    }
    last = out.phase;
    return out;
  };
  ASSERT_TRUE(seq.request_home());
  for (int i = 0; i < 5; ++i) tick();
  control::SetPointSource src;
  src.fixed = {-30.0, 0.0};
  ASSERT_TRUE(seq.request_cut(3, src));
  int finished = 0;
  for (int i = 0; i < 20000 && last != common::Phase::kDone; ++i) {
    const auto out = tick();
    ASSERT_NE(out.phase, common::Phase::kFault) << common::fault_name(out.fault);
    finished += out.slice_finished ? 1 : 0;
  }
  EXPECT_EQ(finished, 3);
  ASSERT_EQ(contact_edge_z.size(), 3U);
  for (std::size_t k = 0; k < 3; ++k) {
    // Contact where the food begins (within the ticks the debounce takes), not in the air.
    EXPECT_LE(contact_edge_z[k], kTop) << "slice " << k;
    EXPECT_GT(contact_edge_z[k], kTop - 0.001) << "slice " << k;
  }
}

TEST(Sequencer, AStuckSliceEndsAtTheTimeOutWithoutAFault) {
  auto c = cell("potato");  // fruit knife on potato: stuck under the labelling policy
  control::SetPointSource src;
  src.fixed = {-15.0, 0.01};
  ASSERT_TRUE(c.sequencer().request_cut(1, src));
  control::SequencerOutput out;
  bool finished = false;
  int flagged = 0, flagged_on_finish = 0;
  learn::SliceMeter meter(learn::RewardParams::from_config(test::config()));
  for (int i = 0; i < 5000 && out.phase != Phase::kDone; ++i) {
    const auto& o = c.rt_tick();
    out = o.seq;
    finished = finished || out.slice_finished;
    ASSERT_NE(out.phase, Phase::kFault) << common::fault_name(out.fault);
    // The row says so, on the slice's last tick only: what the reward meter and a log read.
    const bool flag = (out.ctrl.limits & common::kLimitSliceTimeout) != 0U;
    flagged += flag ? 1 : 0;
    flagged_on_finish += flag && out.slice_finished ? 1 : 0;
    (void)meter.rt_add(sim::log_record(o, c.time_s()));
  }
  EXPECT_TRUE(finished);
  EXPECT_FALSE(c.sequencer().last_slice().cut);
  EXPECT_NEAR(c.sequencer().last_slice().time_s, test::config().safety.slice_timeout_s, 0.02);
  EXPECT_EQ(flagged, 1);
  EXPECT_EQ(flagged_on_finish, 1);
  EXPECT_TRUE(meter.last().timed_out);
  EXPECT_FALSE(meter.last().cut);
}

TEST(Sequencer, ASliceThatReachesTheBoardRaisesNoTimeOutFlag) {
  auto c = cell("cucumber");
  control::SetPointSource src;
  src.fixed = {-30.0, 0.0};
  ASSERT_TRUE(c.sequencer().request_cut(2, src));
  int finished = 0, flagged = 0;
  learn::SliceMeter meter(learn::RewardParams::from_config(test::config()));
  int measured = 0;
  for (int i = 0; i < 20000 && c.sequencer().phase() != Phase::kDone; ++i) {
    const auto& o = c.rt_tick();
    finished += o.seq.slice_finished ? 1 : 0;
    flagged += (o.seq.ctrl.limits & common::kLimitSliceTimeout) != 0U ? 1 : 0;
    if (meter.rt_add(sim::log_record(o, c.time_s()))) {
      ++measured;
      EXPECT_TRUE(meter.last().cut);
      EXPECT_FALSE(meter.last().timed_out);
    }
  }
  EXPECT_EQ(finished, 2);
  EXPECT_EQ(measured, 2);
  EXPECT_EQ(flagged, 0);
  EXPECT_EQ(common::limit_names(common::kLimitSliceTimeout), "slice_timeout");
}

TEST(Sequencer, ForceBeyondTheLimitLatchesAFaultStopsRetractsAndWaitsForReset) {
  auto cfg = test::config();
  // Just above the 30 N target (the validated configuration would refuse this): the transients
  // at the stroke reversals in potato (peaks near 38 N, docs/img/potato_serrated_saw.png) cross it.
  cfg.safety.force_limit_n = 31;
  auto c = cell("potato", sim::KnifeId::kSerrated, cfg);
  control::SetPointSource src;
  src.fixed = {-30.0, 0.02};
  ASSERT_TRUE(c.sequencer().request_cut(1, src));
  auto out = c.run_until_settled(30);
  ASSERT_EQ(out.phase, Phase::kFault);
  EXPECT_EQ(c.sequencer().safety().latched(), Fault::kForceLimit);
  const double z_fault = c.plant().arm().position().z();
  for (int i = 0; i < 300; ++i) out = c.rt_tick().seq;  // stop, then retract
  EXPECT_GT(c.plant().arm().position().z(), z_fault + 0.02);
  EXPECT_FALSE(c.sequencer().request_cut(1, src)) << "motion refused until reset";
  EXPECT_TRUE(c.sequencer().request_reset());
  EXPECT_EQ(c.rt_tick().seq.phase, Phase::kIdle);
}

TEST(Sequencer, ALateralPushBeyondTheLimitLatchesForceLimitOnTheFirstTickThatMeasuresIt) {
  // Fy is none of the controller's business (it presses on z and saws on x): only the supervisor
  // sees it, on all six axes.
  const auto cfg = test::config();
  auto c = cell("potato", sim::KnifeId::kSerrated, cfg);
  control::SetPointSource src;
  src.fixed = {-30.0, 0.02};
  ASSERT_TRUE(c.sequencer().request_cut(1, src));
  control::StepOutput out;
  for (int i = 0; i < 3000 && out.seq.phase != Phase::kCutting; ++i) out = c.rt_tick();
  ASSERT_EQ(out.seq.phase, Phase::kCutting);
  for (int i = 0; i < 50; ++i) out = c.rt_tick();
  EXPECT_LT(std::abs(out.wrench[1]), 5.0) << "no lateral force before the push";
  c.io().set_lateral_push(200.0);
  int ticks = 0;
  bool crossed_earlier = false;
  while (out.seq.phase != Phase::kFault && ticks < 20) {
    out = c.rt_tick();
    ++ticks;
    if (out.seq.phase != Phase::kFault && std::abs(out.wrench[1]) > cfg.safety.force_limit_n)
      crossed_earlier = true;
  }
  ASSERT_EQ(out.seq.phase, Phase::kFault);
  EXPECT_EQ(c.sequencer().safety().latched(), Fault::kForceLimit);
  EXPECT_FALSE(crossed_earlier) << "a tick measured |Fy| beyond the limit and did not latch";
  EXPECT_GT(std::abs(out.wrench[1]), cfg.safety.force_limit_n) << "the tick that latched saw Fy";
  EXPECT_LT(std::abs(out.wrench[2]), cfg.safety.force_limit_n) << "Fz alone would not have";
  EXPECT_LE(ticks, 2) << "the first or second tick after the push (the 30 Hz filter's rise)";
  EXPECT_EQ(out.seq.cmd.kind, common::MotionCommand::kStop) << "the knife is stopped at once";
}

TEST(Sequencer, SensorStreamStoppingMidCutFaultsWithinTheAgeAndStopsTheKnife) {
  auto c = cell("potato", sim::KnifeId::kSerrated);
  control::SetPointSource src;
  src.fixed = {-30.0, 0.02};
  ASSERT_TRUE(c.sequencer().request_cut(1, src));
  control::SequencerOutput out;
  for (int i = 0; i < 3000 && out.phase != Phase::kCutting; ++i) out = c.rt_tick().seq;
  ASSERT_EQ(out.phase, Phase::kCutting);
  for (int i = 0; i < 100; ++i) out = c.rt_tick().seq;  // 1 s into the cut
  c.io().set_sensor_silent(true);
  const double t0 = c.time_s();  // the last sample arrived just before this
  int ticks = 0;
  while (out.phase != Phase::kFault && ticks < 100) {
    out = c.rt_tick().seq;
    ++ticks;
  }
  ASSERT_EQ(out.phase, Phase::kFault);
  EXPECT_EQ(c.sequencer().safety().latched(), Fault::kSensorStale);
  // Latched at the first tick where the sample is older than 20 ms: the tick at +30 ms
  // (ticks every 10 ms; the physics after that tick is not counted).
  const double latched_at = c.time_s() - 0.010 - t0;
  EXPECT_GT(latched_at, 0.020 - 1e-9);
  EXPECT_LE(latched_at, 0.020 + 0.010 + 1e-9);
  double peak = 0;
  for (int i = 0; i < 50; ++i) {
    (void)c.rt_tick();
    peak = std::max(peak, std::abs(c.plant().contact_force_base().z()));
  }
  EXPECT_LT(peak, 60.0);  // no force beyond the limit while stopping blind
  EXPECT_LT(std::abs(c.plant().arm().velocity().x()), 1e-3);
}

TEST(Sequencer, OperatorStopIsImmediateAndNamed) {
  auto c = cell("tofu");
  control::SetPointSource src;
  ASSERT_TRUE(c.sequencer().request_cut(1, src));
  for (int i = 0; i < 50; ++i) (void)c.rt_tick();
  c.sequencer().request_stop();
  const auto out = c.rt_tick().seq;
  EXPECT_EQ(out.phase, Phase::kFault);
  EXPECT_EQ(out.fault, Fault::kOperatorStop);
  EXPECT_EQ(out.cmd.kind, control::MotionCommand::kStop);
}

TEST(Sequencer, BoardWorkspaceAndStartFollowTheEdgeOfTheKnifeThatIsDown) {
  // Two knives whose edges sit 19 and 21 cm below the TCP: the same board height means
  // different TCP heights, and the first approach brings either edge to the same place.
  control::SequencerConfig sc;
  sc.edge_offset_m[0][2] = -0.19;
  sc.edge_offset_m[1][2] = -0.21;
  sc.edge_offset_m[1][1] = 0.004;
  sc.board_z_m = 0.0;
  sc.start_edge_m[0] = 0.0;
  sc.start_edge_m[1] = 0.0;
  sc.start_edge_m[2] = 0.05;
  control::SafetyLimits lim;
  lim.workspace_min_m[2] = -0.002;  // the edge may not go 2 mm below the board's top
  for (const int k : {0, 1}) {
    control::Sequencer seq(sc, control::ControllerParams::from_config(test::config().control), lim,
                           0.01);
    const double q6 = k == 0 ? 0.0 : M_PI;
    control::SequencerInput in;
    in.q6_rad = q6;
    in.motion_done = true;
    in.tcp_m[2] = 0.30;
    const auto tick = [&](double t) {
      in.now_ns = static_cast<common::TimeNs>(t * 1e9);
      in.safety.sensor_stamp_ns = in.now_ns;
      in.safety.robot_stamp_ns = in.now_ns;
      return seq.rt_tick(in);
    };
    double t = 1.0;
    ASSERT_TRUE(seq.request_home());
    auto out = tick(t += 0.01);
    ASSERT_EQ(out.cmd.kind, control::MotionCommand::kMoveL);
    EXPECT_NEAR(out.cmd.target_m[2], 0.05 - sc.edge_offset_m[k][2], 1e-12) << k;
    EXPECT_NEAR(out.cmd.target_m[1], -sc.edge_offset_m[k][1], 1e-12) << k;
    // Descending through free air, then pressing: contact, cutting; the slice ends when this
    // knife's edge is at the board.
    in.tcp_m[2] = out.cmd.target_m[2];
    for (int i = 0; i < 5; ++i) tick(t += 0.01);  // home done
    control::SetPointSource src;
    ASSERT_TRUE(seq.request_cut(1, src));
    for (int i = 0; i < 5; ++i) tick(t += 0.01);  // the move above: done at once here
    int ticks = 0;
    bool finished = false;
    while (!finished && ticks < 3000) {
      ++ticks;
      in.fz_n = seq.phase() == common::Phase::kApproach && ticks > 20 ? -5.0 : 0.0;
      if (seq.phase() == common::Phase::kCutting) in.fz_n = -20.0;
      // At the board the knife presses on it until the force target is met.
      if (in.tcp_m[2] + sc.edge_offset_m[k][2] <= sc.board_z_m) in.fz_n = -30.0;
      out = tick(t += 0.01);
      in.tcp_m[2] -= 0.0005;
      finished = out.slice_finished;
      ASSERT_NE(out.phase, common::Phase::kFault) << k << " " << common::fault_name(out.fault);
    }
    ASSERT_TRUE(finished) << k;
    EXPECT_TRUE(seq.last_slice().cut) << k;
    EXPECT_NEAR(in.tcp_m[2] + 0.0005 + sc.edge_offset_m[k][2], sc.board_z_m, 0.0011) << k;
    // The workspace box is the edge's: 2 mm below the board latches, with either knife.
    in.tcp_m[2] = -0.003 - sc.edge_offset_m[k][2];
    out = tick(t += 0.01);
    EXPECT_EQ(out.fault, common::Fault::kWorkspace) << k;
  }
}
