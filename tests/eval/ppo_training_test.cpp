// PPO through the daemon's control step in lockstep: the agent's reward bookkeeping is the
// meter's, episodes end as terminal at the board and truncated at stroke boundaries, training is
// deterministic for a seed, and it improves the reward on a food from scratch.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "../sim/sim_fixture.hpp"
#include "robocut/eval/ppo_training.hpp"
#include "robocut/learn/agent.hpp"
#include "robocut/learn/model_file.hpp"
#include "robocut/log/session_log.hpp"
#include "robocut/replay/replay.hpp"
#include "robocut/sim/lockstep_cell.hpp"

using namespace robocut;

TEST(PolicyAgent, StepRewardsSumToTheSlicesReturnAndOnlyTheBoardIsTerminal) {
  const auto& cfg = test::config();
  for (auto [food, knife] : {std::pair{"cucumber", sim::KnifeId::kFruit},
                             std::pair{"baguette", sim::KnifeId::kSerrated}}) {
    sim::LockstepCell cell(test::foods(), test::knives(), cfg, food, 3, knife);
    learn::Ppo ppo(cfg.learn, cfg.reward.gamma);
    learn::PolicyMailbox box(cfg.learn);
    box.publish_from(ppo);
    rt::SpscRing<learn::AgentEvent> ring(4096);
    learn::AgentOptions ao;
    ao.random_init_episodes = 0;  // keep the start set-points: a cut that reaches the board
    learn::PolicyAgent agent(cfg, box, &ring, ao, cell.plant().food_top_z_m());
    ASSERT_TRUE(cell.sequencer().request_cut(1, agent.source({-30.0, 0.02})));
    double sum = 0;
    int steps = 0, ends = 0, terminal = 0;
    bool last_terminal = false;
    for (int i = 0; i < 6000 && cell.sequencer().phase() != common::Phase::kDone; ++i) {
      const auto& o = cell.rt_tick();
      agent.rt_on_row(sim::log_record(o, cell.time_s()));
      learn::AgentEvent e;
      while (ring.try_pop(e)) {
        if (e.kind == learn::AgentEvent::Kind::kStep) {
          sum += e.step.reward;
          ++steps;
        } else {
          ++ends;
          terminal += e.terminal ? 1 : 0;
          last_terminal = e.terminal;
        }
      }
    }
    const auto& m = agent.meter().last();
    ASSERT_TRUE(m.cut) << food;
    EXPECT_EQ(steps, m.steps) << food;
    EXPECT_NEAR(sum, m.return_sum, 1e-9) << food;
    EXPECT_EQ(ends, m.episodes) << food;
    EXPECT_EQ(terminal, 1) << food;
    EXPECT_TRUE(last_terminal) << food;
    EXPECT_EQ(agent.stats().dropped.load(), 0) << food;
  }
}

TEST(PolicyAgent, ASliceThatTimesOutEndsTruncatedWithThePenaltyOnItsLastStep) {
  auto cfg = test::config();
  cfg.safety.slice_timeout_s = 2.0;  // potato with the fruit knife stalls: the time-out ends it
  sim::LockstepCell cell(test::foods(), test::knives(), cfg, "potato", 3, sim::KnifeId::kFruit);
  learn::Ppo ppo(cfg.learn, cfg.reward.gamma);
  learn::PolicyMailbox box(cfg.learn);
  box.publish_from(ppo);
  rt::SpscRing<learn::AgentEvent> ring(4096);
  learn::AgentOptions ao;
  ao.random_init_episodes = 0;
  learn::PolicyAgent agent(cfg, box, &ring, ao, cell.plant().food_top_z_m());
  ASSERT_TRUE(cell.sequencer().request_cut(1, agent.source({-20.0, 0.0})));
  learn::AgentEvent last_step{}, last_end{};
  for (int i = 0; i < 3000 && cell.sequencer().phase() != common::Phase::kDone; ++i) {
    const auto& o = cell.rt_tick();
    agent.rt_on_row(sim::log_record(o, cell.time_s()));
    learn::AgentEvent e;
    while (ring.try_pop(e)) (e.kind == learn::AgentEvent::Kind::kStep ? last_step : last_end) = e;
  }
  ASSERT_FALSE(agent.meter().last().cut);
  EXPECT_EQ(last_end.kind, learn::AgentEvent::Kind::kEpisodeEnd);
  EXPECT_FALSE(last_end.terminal);  // truncated: PPO bootstraps from the critic
  EXPECT_FALSE(last_end.faulted);
  EXPECT_LT(last_step.step.reward, -cfg.reward.timeout_penalty + 1.0);
}

TEST(PpoTraining, SameSeedGivesTheSameModelAndTheRewardImprovesFromScratch) {
  const auto ls = test::lockstep();
  auto train = [&](int seed) {
    learn::Ppo ppo(test::config().learn, test::config().reward.gamma);
    eval::TrainSpec s;
    s.food = "cucumber";
    s.slices = 8;
    s.seed = static_cast<std::uint64_t>(seed);
    const auto r = eval::run_ppo(ls, ppo, s);
    return std::pair{r, learn::serialize_model(ppo, {"fruit", "cucumber", 8})};
  };
  const auto [a, ma] = train(1);
  const auto [b, mb] = train(1);
  EXPECT_EQ(ma, mb);
  ASSERT_EQ(a.slices.size(), 8U);
  EXPECT_EQ(a.dropped, 0);
  EXPECT_GT(a.episodes.size(), 8U);
  // Learning: the mean R of the last 3 slices above that of the first 3 (the random
  // exploration), as measured: 0.53 -> 1.08.
  double first = 0, last = 0;
  for (int i = 0; i < 3; ++i) {
    first += a.slices[static_cast<std::size_t>(i)].reward / 3;
    last += a.slices[a.slices.size() - 1 - static_cast<std::size_t>(i)].reward / 3;
  }
  EXPECT_GT(last, first + 0.2);
}

TEST(PpoTraining, ALearningRunsLogIsReplayedAndMeasuredAsTheRunMeasuredIt) {
  // From scratch: the first episodes start at random set-points and PPO moves them, so the
  // set-points change within the cut. The log's metrics are the run's (to the log's rounding),
  // and the replay, with the recorded set-points as the policy's decisions, reproduces every
  // command, phase and slice outcome.
  const auto ls = test::lockstep();
  const std::string path = ::testing::TempDir() + "/ppo_run.csv";
  learn::Ppo ppo(test::config().learn, test::config().reward.gamma);
  eval::TrainSpec s;
  s.food = "cucumber";
  s.slices = 3;
  s.seed = 2;
  eval::TrainResult r;
  {
    log::SessionLogWriter w(path, {{"food", "cucumber"}, {"knife", "fruit"}});
    s.log = &w;
    r = eval::run_ppo(ls, ppo, s);
  }
  ASSERT_EQ(r.slices.size(), 3U);
  const auto from_log =
      learn::metrics_from_log(path, learn::RewardParams::from_config(test::config()));
  ASSERT_EQ(from_log.size(), 3U);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_STREQ(learn::outcome_name(from_log[i]), learn::outcome_name(r.slices[i])) << i;
    EXPECT_EQ(from_log[i].steps, r.slices[i].steps) << i;
    EXPECT_EQ(from_log[i].episodes, r.slices[i].episodes) << i;
    EXPECT_NEAR(from_log[i].reward, r.slices[i].reward, 1e-5 * std::abs(r.slices[i].reward) + 1e-6)
        << i;
  }
  const auto rep = replay::replay_session(path, test::config());
  EXPECT_FALSE(rep.diverged()) << (rep.divergences.empty() ? "" : rep.divergences[0].what);
  ASSERT_EQ(rep.requests.size(), 1U);
  EXPECT_NE(rep.requests[0].find("recorded set-points"), std::string::npos) << rep.requests[0];
  EXPECT_EQ(rep.slices.size(), 3U);
}

namespace {

std::vector<learn::SliceMetrics> slices_with(const std::vector<double>& r) {
  std::vector<learn::SliceMetrics> s(r.size());
  for (std::size_t i = 0; i < r.size(); ++i) {
    s[i].reward = r[i];
    s[i].cut = true;
  }
  return s;
}

}  // namespace

TEST(Convergence, ConvergedIsTheLastOfThreeCutSlicesWithFlatRewardAndLowEntropy) {
  const auto s = slices_with({0.5, 1.0, 1.02, 0.99, 1.01});
  // Entropy low from slice 2 on; R flat from slice 2 on.
  const std::vector<double> ent{1.3, 0.6, 0.5, 0.4, 0.3};
  EXPECT_FALSE(eval::converged_over(s, ent, 2));  // slices 1-3: R 0.5 is outside the band
  EXPECT_TRUE(eval::converged_over(s, ent, 3));
  EXPECT_EQ(eval::convergence_slice(s, ent), 4);
  auto stuck = s;
  stuck[1].cut = false;  // slice 2 stuck: the first window without it is slices 3-5
  EXPECT_EQ(eval::convergence_slice(stuck, ent), 5);
  const std::vector<double> high{1.3, 0.6, 0.5, 0.8, 0.3};
  EXPECT_EQ(eval::convergence_slice(s, high), -1) << "slice 4's entropy is in every later window";
  EXPECT_FALSE(eval::converged_over(s, ent, 1)) << "a window needs three slices";
  EXPECT_FALSE(eval::converged_over(s, ent, 5)) << "past the last slice";
}

TEST(Pretrain, TheModelToShipIsTheLowestEntropyOfTheCandidatesThatEndConverged) {
  std::vector<eval::PretrainCandidate> c(4);
  c[0] = {1, true, 0.50, 1.02, 20};
  c[1] = {2, false, 0.05, 1.10, 12};  // lowest entropy, but not converged at the end
  c[2] = {3, true, 0.11, 1.01, 17};
  c[3] = {4, true, 0.11, 1.05, 15};  // ties with seed 3: the lower seed wins
  EXPECT_EQ(eval::pick_pretrained(c), 2);
  c[2].converged_at_end = false;
  EXPECT_EQ(eval::pick_pretrained(c), 3);
  for (auto& x : c) x.converged_at_end = false;
  EXPECT_EQ(eval::pick_pretrained(c), -1) << "nothing converged, nothing to ship";
  EXPECT_EQ(eval::pick_pretrained({}), -1);
}

TEST(Pretrain, ACandidateThatSettledMoreThanFivePercentBelowTheBestConvergedRIsNotShipped) {
  // The baguette runs of 2026-12-25: seed 20 settled lowest (0.19 nats) at R 1.041, 6.2 % below
  // seed 3's 1.110; its fine-tuning on the other serrated foods then converged in 0 of 20 runs.
  std::vector<eval::PretrainCandidate> c(4);
  c[0] = {3, true, 0.62, 1.110, 16};
  c[1] = {19, true, 0.29, 1.100, 18};
  c[2] = {20, true, 0.19, 1.041, 20};
  c[3] = {9, false, 0.10, 1.200, 12};  // the best R, but not converged: sets no bar
  EXPECT_EQ(eval::pick_pretrained(c), 1);
  c[2].r_last3 = 1.110 * 0.951;  // within 5 %: it competes, and its entropy wins
  EXPECT_EQ(eval::pick_pretrained(c), 2);
  // Negative rewards (a hard food): 5 % of the best R's magnitude below it.
  c[0].r_last3 = -0.100;
  c[1].r_last3 = -0.104;
  c[2].r_last3 = -0.106;
  EXPECT_EQ(eval::pick_pretrained(c), 1);
}

TEST(Pretrain, ACandidateIsConvergedAtTheEndOnlyIfItsLastThreeSlicesMeetTheCriterion) {
  eval::TrainResult r;
  r.slices = slices_with({1.0, 1.0, 1.0, 1.0});
  r.slice_entropy = {0.2, 0.3, 0.4, 0.9};  // converged over slices 1-3, not at the end
  r.convergence.slice = eval::convergence_slice(r.slices, r.slice_entropy);
  r.last3.r = 1.0;
  const auto c = eval::pretrain_candidate(7, r);
  EXPECT_EQ(c.seed, 7);
  EXPECT_EQ(c.converged_at_slice, 3);
  EXPECT_FALSE(c.converged_at_end);
  EXPECT_NEAR(c.entropy_last3, (0.3 + 0.4 + 0.9) / 3, 1e-12);
  r.slice_entropy.back() = 0.5;
  EXPECT_TRUE(eval::pretrain_candidate(7, r).converged_at_end);
}
