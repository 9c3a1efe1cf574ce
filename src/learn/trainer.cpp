#include "robocut/learn/trainer.hpp"

#include <tuple>

namespace robocut::learn {

Trainer::Trainer(const common::Config& cfg, Ppo& ppo, PolicyMailbox& box, bool learning)
    : ppo_(ppo),
      box_(box),
      sp_box_(SetPointBox::from_config(cfg)),
      random_init_(cfg.learn.random_init_episodes),
      learning_(learning) {
  ep_.steps.reserve(256);
}

void Trainer::publish_after(const Obs& at) {
  const bool have = ppo_.episodes >= random_init_;
  double fz = sp_box_.fz_min_n, vs = 0;
  if (have) std::tie(fz, vs) = ppo_.best_initial(at, sp_box_);
  last_.next_fz_n = fz;
  last_.next_vs_cm_s = vs;
  box_.publish_from(ppo_, have, fz, vs);
}

void Trainer::publish_start() {
  // The state of a knife that has just touched the food: not moving, pressing lightly.
  publish_after(make_observation(0, -0.005, 0, -2.0, 0, 0));
}

bool Trainer::consume(const AgentEvent& e) {
  if (e.kind == AgentEvent::Kind::kStep) {
    ep_.steps.push_back(e.step);
    ent_sum_ += e.entropy;
    return false;
  }
  EpisodeRecord rec;
  rec.slice = e.slice;
  rec.episode = e.episode;
  rec.steps = static_cast<int>(ep_.steps.size());
  rec.terminal = e.terminal;
  rec.slice_end = e.slice_end;
  rec.faulted = e.faulted;
  rec.entropy = ep_.steps.empty() ? 0.0 : ent_sum_ / static_cast<double>(ep_.steps.size());
  for (const auto& s : ep_.steps) rec.episode_return += s.reward;
  if (learning_ && !e.faulted && !ep_.steps.empty()) {
    ep_.next_obs = e.next_obs;
    ep_.terminal = e.terminal;
    rec.update = ppo_.update(ep_);
    rec.updated = true;
    ++updates_;
  }
  last_ = rec;
  publish_after(e.next_obs);
  ep_.steps.clear();
  ent_sum_ = 0;
  return true;
}

}  // namespace robocut::learn
