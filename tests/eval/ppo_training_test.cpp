// PPO through the daemon's control step in lockstep: the agent's reward bookkeeping is the
// meter's, episodes end as terminal at the board and truncated at stroke boundaries, training is
// deterministic for a seed, and it improves the reward on a food from scratch.
#include <gtest/gtest.h>

#include "../sim/sim_fixture.hpp"
#include "robocut/eval/ppo_training.hpp"
#include "robocut/learn/agent.hpp"
#include "robocut/learn/model_file.hpp"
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
