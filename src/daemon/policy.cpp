// The learner thread's PPO work: a cut whose set-points the agent on the control thread moves
// (learn::PolicyAgent, in the ControlLoop), with the PPO updates here between its episodes
// (learn::Trainer, the same object lockstep training uses), the model saved after every slice,
// and the model the daemon holds for status and save_model.
#include <unistd.h>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <filesystem>

#include "learner.hpp"
#include "robocut/common/files.hpp"
#include "robocut/common/knife.hpp"

namespace robocut::daemon {

using common::Fault;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

json update_json(const learn::EpisodeRecord& e) {
  json j{
      {"slice", e.slice},           {"episode", e.episode},     {"steps", e.steps},
      {"return", e.episode_return}, {"entropy", e.entropy},     {"terminal", e.terminal},
      {"updated", e.updated},       {"next_fz_n", e.next_fz_n}, {"next_vs_cm_s", e.next_vs_cm_s}};
  if (e.updated) {
    const auto& u = e.update;
    j["epochs"] = u.epochs;
    j["kl_stop"] = u.kl_stop;
    j["approx_kl"] = u.approx_kl;
    j["stale_kl"] = u.stale_kl;
    j["gradient_steps"] = u.gradient_steps;
    j["policy_loss"] = u.policy_loss;
    j["value_loss"] = u.value_loss;
    j["explained_variance"] = u.explained_variance;
    j["lr"] = u.lr;
    j["update_ms"] = u.update_ms;
  }
  return j;
}

}  // namespace

std::string Learner::knife_policy_path(common::Knife k) const {
  return common::config_relative(ctx_.cfg, k == common::Knife::kFruit
                                               ? ctx_.cfg.paths.fruit_policy
                                               : ctx_.cfg.paths.serrated_policy);
}

Learner::LoadedPolicy Learner::read_policy(const std::string& path) const {
  LoadedPolicy p;
  p.ppo = std::make_unique<learn::Ppo>(ctx_.cfg.learn, ctx_.cfg.reward.gamma);
  p.info = learn::load_model_to_train(path, *p.ppo);
  p.file = fs::absolute(path).string();
  return p;
}

void Learner::install_policy(LoadedPolicy p) {
  spdlog::info("PPO model {} loaded ({} knife, trained on {}, {} episodes)", p.file, p.info.knife,
               p.info.trained_on, p.ppo->episodes);
  const std::lock_guard<std::mutex> l(policy_mu_);
  ppo_ = std::move(p.ppo);
  info_ = p.info;
  policy_file_ = p.file;
  policy_error_.clear();
  have_episode_ = false;
  snapshot_policy_locked();
}

json Learner::policy_json() const {
  const std::lock_guard<std::mutex> l(snap_mu_);
  return policy_snapshot_;
}

void Learner::snapshot_policy_locked() {
  json j = policy_json_locked();
  const std::lock_guard<std::mutex> l(snap_mu_);
  policy_snapshot_ = std::move(j);
}

json Learner::policy_json_locked() const {
  json j{{"loaded", ppo_ != nullptr}};
  if (!ppo_) {
    if (!policy_error_.empty()) j["error"] = policy_error_;
    return j;
  }
  j["file"] = policy_file_;
  j["knife"] = info_.knife;
  j["trained_on"] = info_.trained_on;
  j["trained_slices"] = info_.slices;
  j["trained_episodes"] = ppo_->episodes;
  j["learning_rate"] = ppo_->learning_rate();
  j["running"] = policy_running_;
  j["learning"] = policy_learning_;
  j["job"] = policy_job_;
  j["updates"] = policy_updates_;
  j["slices"] = policy_slices_;
  j["saves"] = policy_saves_;
  j["saved_to"] = saved_file_.empty() ? json(nullptr) : json(saved_file_);
  if (!policy_error_.empty()) j["error"] = policy_error_;
  j["last_episode"] = have_episode_ ? update_json(last_episode_) : json(nullptr);
  return j;
}

json Learner::save_policy(const std::string& path) {
  std::string bytes;
  {
    const std::lock_guard<std::mutex> l(policy_mu_);
    if (!ppo_) throw RefusedError("no PPO model is loaded: cut --policy ppo --model FILE first");
    bytes = learn::serialize_model(*ppo_, info_);
  }
  fs::create_directories(fs::path(path).parent_path());
  common::write_file_atomic(path, bytes);  // temporary file, fsync, rename
  const std::lock_guard<std::mutex> l(policy_mu_);
  return {{"path", path}, {"bytes", bytes.size()}, {"knife", info_.knife}};
}

std::deque<json> Learner::take_policy_events() {
  std::deque<json> r;
  const std::lock_guard<std::mutex> l(mu_);
  r.swap(policy_events_);
  return r;
}

void Learner::on_episode(const LearnerJob& lj, const learn::EpisodeRecord& rec, json& curve) {
  json ev = update_json(rec);
  curve.push_back(ev);
  ev["event"] = "episode";
  ev["job"] = lj.job;
  std::string save_error;
  {
    const std::lock_guard<std::mutex> l(policy_mu_);
    last_episode_ = rec;
    have_episode_ = true;
    if (rec.updated) ++policy_updates_;
    if (rec.slice_end) {
      ++policy_slices_;
      if (policy_learning_) {
        // After every slice: the model as it stands, for the next start or for the operator.
        ++info_.slices;
        if (!lj.req.food.empty() && info_.trained_on.find(lj.req.food) == std::string::npos)
          info_.trained_on =
              info_.trained_on == "-" ? lj.req.food : info_.trained_on + "," + lj.req.food;
        const std::string path = ctx_.cfg.paths.model_dir + "/ppo_" + info_.knife + "_last.model";
        try {
          fs::create_directories(ctx_.cfg.paths.model_dir);
          common::write_file_atomic(path, learn::serialize_model(*ppo_, info_));
          saved_file_ = path;
          ++policy_saves_;
          ev["saved_to"] = path;
        } catch (const std::exception& e) {
          save_error = e.what();
          policy_error_ = "saving the model after slice " + std::to_string(rec.slice + 1) +
                          " failed: " + save_error;
          ev["save_error"] = policy_error_;
        }
      }
    }
    snapshot_policy_locked();
  }
  if (!save_error.empty()) spdlog::error("PPO model not saved: {}", save_error);
  {
    const std::lock_guard<std::mutex> l(mu_);
    policy_events_.push_back(std::move(ev));
    if (policy_events_.size() > 1024) policy_events_.pop_front();  // nobody takes them
  }
  const std::uint64_t one = 1;
  (void)!::write(result_fd_, &one, sizeof one);  // wake the command loop
}

std::optional<common::Knife> Learner::knife_down_for_cut(LearnerResult& res) const {
  const auto down = common::knife_down(ctx_.loop.status().q6_rad);
  if (!down) {
    res.code = errc::kRefused;
    res.message = "no knife is down (wrist 3 is between the knives): switch-knife or home first";
  }
  return down;
}

LearnerResult Learner::policy_cut(const LearnerJob& lj) {
  LearnerResult res;
  res.job = lj.job;
  auto& loop = ctx_.loop;
  const auto down = knife_down_for_cut(res);
  if (!down) return res;
  const std::string knife(common::knife_name(*down));
  // A file is parsed and checked before it replaces the held model: a refused one changes nothing.
  try {
    bool have = false;
    {
      const std::lock_guard<std::mutex> l(policy_mu_);
      have = ppo_ && info_.knife == knife;
    }
    if (!lj.req.model.empty() || !have) {
      LoadedPolicy p = read_policy(lj.req.model.empty() ? knife_policy_path(*down) : lj.req.model);
      if (p.info.knife != "-" && p.info.knife != knife) {
        res.code = errc::kRefused;
        res.message = "the model " + p.file + " was trained for the " + p.info.knife +
                      " knife, but the " + knife +
                      " knife is down: switch-knife, or give a model of this knife";
        return res;
      }
      install_policy(std::move(p));
    }
  } catch (const Error& e) {
    res.code = errc::kIo;
    res.message = std::string("cannot use the PPO model: ") + e.what();
    return res;
  }
  // Events of an earlier cut (a stop between an episode's end and its pick-up) are not this one's.
  learn::AgentEvent ev;
  while (loop.poll_agent(ev)) {
  }
  const bool learning = !lj.req.frozen;
  std::unique_lock<std::mutex> pl(policy_mu_);
  learn::Trainer trainer(ctx_.cfg, *ppo_, loop.policy_mailbox(), learning);
  trainer.publish_start();
  policy_running_ = true;
  policy_learning_ = learning;
  policy_job_ = lj.job;
  snapshot_policy_locked();
  const std::uint64_t seed = static_cast<std::uint64_t>(ctx_.cfg.learn.seed) * 7919 +
                             static_cast<std::uint64_t>(ppo_->episodes);
  pl.unlock();
  const auto end_session = [&] {
    const std::lock_guard<std::mutex> l(policy_mu_);
    policy_running_ = false;
    snapshot_policy_locked();
  };

  ControlRequest r;
  r.kind = RequestKind::kCut;
  r.count = lj.req.slices;
  r.ppo = true;
  r.learning = learning;
  r.seed = seed;
  const learn::SetPointBox box = learn::SetPointBox::from_config(ctx_.cfg);
  r.fz_n = lj.req.fz_n.value_or(box.fz_min_n);
  r.vs_mps = lj.req.vs_cm_s.value_or(0.0) * 0.01;
  ControlEvent e;
  try {
    submit(lj.job, r, e);
  } catch (...) {
    end_session();
    throw;
  }
  if (e.kind == EventKind::kRefused) {
    end_session();
    throw RefusedError(e.fault != Fault::kNone
                           ? "refused: fault " + std::string(common::fault_name(e.fault)) +
                                 " is latched; clear it with reset"
                           : std::string("refused: the sequencer is busy"));
  }
  json curve = json::array();
  const auto drain = [&] {
    while (loop.poll_agent(ev)) {
      learn::EpisodeRecord rec;
      bool ended = false;
      {
        const std::lock_guard<std::mutex> l(policy_mu_);
        ended = trainer.consume(ev);  // the update runs here (tens of ms, off the RT threads)
        if (ended) rec = trainer.last();
      }
      if (ended) on_episode(lj, rec, curve);
    }
  };
  bool done = false;
  while (!done && run_.load()) {
    drain();
    // 5 ms: the agent's ring is polled; the job's end comes as an event.
    done = wait(lj.job, {EventKind::kJobDone}, e, 0.005);
  }
  drain();  // the last slice's episode end is queued before the job's end event
  end_session();
  if (!done) throw RefusedError("the daemon is stopping: the cut was not finished");
  if (e.fault != Fault::kNone) {
    throw FaultError(e.fault, "fault " + std::string(common::fault_name(e.fault)) + ": " +
                                  std::string(common::fault_description(e.fault)) +
                                  "; the knife was stopped. Fix the cause, then robocutctl reset");
  }
  const auto& st = loop.agent_stats();
  res.ok = true;
  res.result = {{"policy", "ppo"},
                {"learning", learning},
                {"episodes", curve},
                {"agent",
                 {{"steps", st.steps.load()},
                  {"episodes", st.episodes.load()},
                  {"policies_adopted", st.adopted.load()},
                  {"limited", st.limited.load()},
                  {"dropped", st.dropped.load()}}},
                {"model", policy_json()}};
  return res;
}

}  // namespace robocut::daemon
