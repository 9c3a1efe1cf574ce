// robocutd --sim with the PPO policy: the agent on the control thread, the updates on the learner
// thread, the model saved after every slice, save_model, and model files that are refused.
// Assertions are on replies, events, counters and files; waits are on those.
#include <unistd.h>

#include <gmock/gmock.h>

#include <filesystem>
#include <fstream>

#include "daemon_fixture.hpp"
#include "robocut/learn/model_file.hpp"
#include "robocut/rt/cpu_latency.hpp"

using namespace robocut;
using test::ApiClient;
using test::json;
using test::SimDaemon;
using ::testing::HasSubstr;

namespace {
learn::Ppo load(const std::string& path, learn::ModelInfo* info = nullptr) {
  const common::Config cfg = common::load_config(ROBOCUT_SOURCE_DIR "/firmware_cfg/robocut.toml");
  learn::Ppo ppo(cfg.learn, cfg.reward.gamma);
  const auto i = learn::load_model(path, ppo);
  if (info != nullptr) *info = i;
  return ppo;
}
}  // namespace

TEST(DaemonPolicy, APpoCutLearnsBetweenEpisodesAndSavesTheModelAfterEverySlice) {
  SimDaemon d("ppo_learn");
  ApiClient c(d.socket());
  ASSERT_TRUE(c.request({{"cmd", "home"}, {"wait", true}})["ok"]);
  std::vector<json> ev;
  const json r = c.request(
      {{"cmd", "cut"}, {"policy", "ppo"}, {"slices", 2}, {"wait", true}, {"food", "cucumber"}},
      &ev);
  ASSERT_TRUE(r["ok"]) << r.dump();
  const json& res = r["result"];
  ASSERT_EQ(res["slices"].size(), 2U);
  for (const auto& s : res["slices"]) {
    EXPECT_EQ(s["outcome"], "cut");
    EXPECT_TRUE(s.contains("reward")) << s.dump();  // the paper's metrics beside the stats
    EXPECT_GT(s.value("ce", 0.0), 0.0);
  }
  // Every episode was trained on, and each update reports its figures.
  const json& eps = res["episodes"];
  ASSERT_GE(eps.size(), 2U);
  int updated = 0, episode_events = 0;
  for (const auto& e : eps) {
    updated += e.value("updated", false) ? 1 : 0;
    if (e.value("updated", false)) {
      EXPECT_GT(e["update_ms"].get<double>(), 0.0);
      EXPECT_TRUE(e.contains("approx_kl"));
      EXPECT_TRUE(e.contains("value_loss"));
      // The lag behind the policy the update starts from is reported, and the trust region is
      // not spent on it: every update applies at least one step.
      EXPECT_GE(e.value("stale_kl", -1.0), 0.0);
      EXPECT_GE(e.value("gradient_steps", 0), 1);
    }
  }
  EXPECT_EQ(updated, static_cast<int>(eps.size()));
  for (const auto& e : ev) episode_events += e.value("event", "") == "episode" ? 1 : 0;
  EXPECT_EQ(episode_events, static_cast<int>(eps.size()));  // what watch shows
  EXPECT_EQ(res["agent"]["dropped"], 0);

  // The model held and saved: the shipped fruit model, trained further on this cut.
  const json st = c.request({{"cmd", "status"}})["result"]["policy"];
  EXPECT_EQ(st["knife"], "fruit");
  EXPECT_THAT(st["file"].get<std::string>(), HasSubstr("ppo_fruit_cucumber.model"));
  EXPECT_EQ(st["running"], false);
  EXPECT_EQ(st["updates"], updated);
  EXPECT_EQ(st["slices"], 2);
  EXPECT_EQ(st["saves"], 2);
  const std::string saved = st["saved_to"];
  learn::ModelInfo info;
  learn::Ppo shipped = load(ROBOCUT_SOURCE_DIR "/firmware_cfg/models/ppo_fruit_cucumber.model");
  learn::Ppo after = load(saved, &info);
  EXPECT_EQ(after.episodes, shipped.episodes + updated);
  EXPECT_EQ(info.knife, "fruit");
  EXPECT_EQ(info.slices, 20 + 2);
  EXPECT_EQ(st["trained_episodes"], after.episodes);
}

TEST(DaemonPolicy, AFrozenCutRunsThePolicyWithoutLearningAndSaveModelWritesWhatIsHeld) {
  SimDaemon d("ppo_frozen");
  ApiClient c(d.socket());
  // Nothing loaded yet: nothing to save.
  const json none = c.request({{"cmd", "save_model"}, {"path", "mine.model"}});
  EXPECT_FALSE(none["ok"]);
  EXPECT_EQ(none["error"]["code"], "refused");
  ASSERT_TRUE(c.request({{"cmd", "home"}, {"wait", true}})["ok"]);
  const json r = c.request({{"cmd", "cut"},
                            {"policy", "ppo"},
                            {"frozen", true},
                            {"slices", 1},
                            {"wait", true},
                            {"record", false}});
  ASSERT_TRUE(r["ok"]) << r.dump();
  for (const auto& e : r["result"]["episodes"]) EXPECT_FALSE(e["updated"].get<bool>());
  EXPECT_FALSE(r["result"]["episodes"].empty());
  const json full = c.request({{"cmd", "status"}})["result"];
  const json& st = full["policy"];
  EXPECT_EQ(st["updates"], 0);
  // threads.cpu_dma_latency_us = 0 is held while the daemon runs, where the device can be written.
  if (::access(rt::kCpuDmaLatencyPath, W_OK) == 0) {
    EXPECT_EQ(full["loop"]["cpu_dma_latency_us"], 0);
  } else {
    EXPECT_TRUE(full["loop"]["cpu_dma_latency_us"].is_null());
  }
  EXPECT_EQ(st["saves"], 0);  // nothing learnt, nothing saved
  EXPECT_GT(st["agent"]["steps"].get<int>(), 0);

  const json s = c.request({{"cmd", "save_model"}, {"path", "mine.model"}});
  ASSERT_TRUE(s["ok"]) << s.dump();
  const std::string path = s["result"]["path"];
  EXPECT_EQ(path, d.dir() + "/models/mine.model");
  learn::Ppo held = load(path);
  learn::Ppo shipped = load(ROBOCUT_SOURCE_DIR "/firmware_cfg/models/ppo_fruit_cucumber.model");
  EXPECT_EQ(held.episodes, shipped.episodes);
  EXPECT_EQ(held.actor().net().params(), shipped.actor().net().params());
}

TEST(DaemonPolicy, AModelFileThatIsCorruptOrOfTheOtherKnifeIsRefusedBeforeAnyMotion) {
  SimDaemon d("ppo_refuse");
  ApiClient c(d.socket());
  ASSERT_TRUE(c.request({{"cmd", "home"}, {"wait", true}})["ok"]);
  const std::string bad = d.dir() + "/bad.model";
  {
    // A real model with one byte of its weights flipped.
    std::ifstream in(ROBOCUT_SOURCE_DIR "/firmware_cfg/models/ppo_fruit_cucumber.model",
                     std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    bytes[bytes.size() - 100] = static_cast<char>(bytes[bytes.size() - 100] ^ 0x40);
    std::ofstream(bad, std::ios::binary) << bytes;
  }
  const auto ticks_cut = [&] {
    return c.request({{"cmd", "status"}})["result"]["slices_done"].get<int>();
  };
  const json r1 =
      c.request({{"cmd", "cut"}, {"policy", "ppo"}, {"model", bad}, {"slices", 1}, {"wait", true}});
  ASSERT_FALSE(r1["ok"]);
  EXPECT_EQ(r1["error"]["code"], "io_error");
  EXPECT_THAT(r1["error"]["message"].get<std::string>(), HasSubstr("bad.model"));
  EXPECT_THAT(r1["error"]["message"].get<std::string>(), HasSubstr("checksum"));
  const json r2 =
      c.request({{"cmd", "cut"},
                 {"policy", "ppo"},
                 {"model", ROBOCUT_SOURCE_DIR "/firmware_cfg/models/ppo_serrated_baguette.model"},
                 {"slices", 1},
                 {"wait", true}});
  ASSERT_FALSE(r2["ok"]);
  EXPECT_EQ(r2["error"]["code"], "refused");
  EXPECT_THAT(r2["error"]["message"].get<std::string>(), HasSubstr("serrated knife"));
  const json st = c.request({{"cmd", "status"}})["result"];
  EXPECT_EQ(ticks_cut(), 0);  // no cut started
  EXPECT_EQ(st["job"], 0);    // motion is free again
  // The held model is still none: neither refused file was taken.
  EXPECT_EQ(st["policy"]["loaded"], false);
}

TEST(DaemonPolicy, ATunedCutCutsEachSliceAtTheTunersPointAndTheLastAtItsRecommendation) {
  SimDaemon d("tuned_cut");
  ApiClient c(d.socket());
  ASSERT_TRUE(c.request({{"cmd", "home"}, {"wait", true}})["ok"]);
  std::vector<json> ev;
  const json r = c.request({{"cmd", "cut"},
                            {"policy", "tuned"},
                            {"slices", 3},
                            {"tune_slices", 2},
                            {"wait", true},
                            {"food", "cheese"}},
                           &ev);
  ASSERT_TRUE(r["ok"]) << r.dump();
  const json& res = r["result"];
  EXPECT_EQ(res["policy"], "tuned");
  ASSERT_EQ(res["slices"].size(), 3U);
  const json& trials = res["trials"];
  ASSERT_EQ(trials.size(), 3U);
  // The first slice at the start (the fruit knife's fixed policy), each later one at the point
  // published after the slice before it, the last at the recommendation.
  EXPECT_DOUBLE_EQ(trials[0]["fz_n"].get<double>(), -30.0);
  EXPECT_DOUBLE_EQ(trials[0]["vs_cm_s"].get<double>(), 0.0);
  for (std::size_t i = 1; i < 3; ++i) {
    EXPECT_DOUBLE_EQ(trials[i]["fz_n"].get<double>(), trials[i - 1]["next_fz_n"].get<double>());
    EXPECT_DOUBLE_EQ(trials[i]["vs_cm_s"].get<double>(),
                     trials[i - 1]["next_vs_cm_s"].get<double>());
    // The rows say so too: the slice's peak force follows its target.
    EXPECT_NEAR(res["slices"][i]["peak_fz_n"].get<double>(), -trials[i]["fz_n"].get<double>(),
                0.35 * std::abs(trials[i]["fz_n"].get<double>()) + 2.0)
        << trials[i].dump();
  }
  EXPECT_FALSE(trials[1]["recommended"].get<bool>());
  EXPECT_TRUE(trials[2]["recommended"].get<bool>());
  EXPECT_TRUE(trials[1]["next_is_recommendation"].get<bool>());
  EXPECT_DOUBLE_EQ(trials[2]["fz_n"].get<double>(), res["recommendation"]["fz_n"].get<double>());
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_DOUBLE_EQ(trials[i]["reward"].get<double>(), res["slices"][i]["reward"].get<double>());
  }
  int tuned_events = 0;
  for (const auto& e : ev) tuned_events += e.value("event", "") == "tuned" ? 1 : 0;
  EXPECT_EQ(tuned_events, 3);
}

TEST(DaemonPolicy, TunerOptionsWithoutTheTunedPolicyOrBeyondTheSlicesAreRefused) {
  SimDaemon d("tuned_bad");
  ApiClient c(d.socket());
  json r = c.request({{"cmd", "cut"}, {"policy", "ppo"}, {"tune_slices", 2}});
  EXPECT_FALSE(r["ok"]);
  EXPECT_THAT(r["error"]["message"].get<std::string>(), HasSubstr("tune_slices"));
  r = c.request({{"cmd", "cut"}, {"policy", "tuned"}, {"slices", 2}, {"tune_slices", 3}});
  EXPECT_FALSE(r["ok"]);
  EXPECT_THAT(r["error"]["message"].get<std::string>(), HasSubstr("more than slices"));
  r = c.request({{"cmd", "cut"}, {"policy", "tuned"}, {"peak_bound_n", "high"}});
  EXPECT_FALSE(r["ok"]);
  EXPECT_THAT(r["error"]["message"].get<std::string>(), HasSubstr("peak_bound_n"));
}
