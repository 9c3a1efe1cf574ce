#include "robocut/learn/trainer.hpp"

#include <tuple>

namespace robocut::learn {

Trainer::Trainer(const common::Config& cfg, Ppo& ppo, PolicyMailbox& box, bool learning)
    : ppo_(ppo),
      box_(box),
      sp_box_(SetPointBox::from_config(cfg)),
      random_init_(cfg.learn.random_init_episodes),
      learning_(learning),
      // The sequencer hands a slice to the policy when the knife, descending at the approach
      // speed and not sawing yet, has pressed `contact_force_n` into the food.
      contact_(make_observation(0, -cfg.control.approach_speed_mps, 0, -cfg.control.contact_force_n,
                                0, 0)) {
  ep_.steps.reserve(256);
}

void Trainer::publish_after(const Obs& at) {
  selector_at_ = at;
  const bool have = ppo_.episodes >= random_init_;
  double fz = sp_box_.fz_min_n, vs = 0;
  if (have) std::tie(fz, vs) = ppo_.best_initial(at, sp_box_);
  last_.next_fz_n = fz;
  last_.next_vs_cm_s = vs;
  box_.publish_from(ppo_, have, fz, vs);
}

void Trainer::publish_start() { publish_after(contact_); }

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
  // The next episode starts where this one ended, or, after a slice, at the next contact: the
  // critic is asked about the state it will be in (at the board it would extrapolate). That
  // contact is the sequencer's hand-over state, not the last slice's first observation: the
  // choice is made before the knife touches the next item, and the force of that first
  // observation (the food's stiffness times the three ticks contact detection takes: 0.8 N on
  // baguette, 4-6 N on lemon and carrot) is, for a model pre-trained on another food, a state
  // its critic has never seen (docs/learning.md, "Initial value selector").
  publish_after(e.slice_end ? contact_ : e.next_obs);
  ep_.steps.clear();
  ent_sum_ = 0;
  return true;
}

}  // namespace robocut::learn
