#include "robocut/learn/agent.hpp"

namespace robocut::learn {

// ---------------------------------------------------------------------------------------------
// PolicyMailbox: a triple buffer. The writer fills back_, then swaps it with the middle slot and
// marks it dirty; the reader swaps its front_ with the middle only when it is dirty. Each side
// owns its slot exclusively between swaps, so a read is never torn and neither side waits.

PolicyMailbox::PolicyMailbox(const common::LearnConfig& cfg) {
  for (auto& s : slots_) s = std::make_unique<PublishedPolicy>(cfg);
}

void PolicyMailbox::publish() noexcept {
  write_slot().version = published_.load(std::memory_order_relaxed) + 1;
  back_ = middle_.exchange(back_ | kDirty, std::memory_order_acq_rel) & 3U;
  published_.fetch_add(1, std::memory_order_relaxed);
}

void PolicyMailbox::publish_from(const Ppo& ppo, bool have_initial, double initial_fz_n,
                                 double initial_vs_cm_s) {
  PublishedPolicy& slot = write_slot();
  slot.actor.copy_from(ppo.actor());
  slot.trained_episodes = ppo.episodes;
  slot.have_initial = have_initial;
  slot.initial_fz_n = initial_fz_n;
  slot.initial_vs_cm_s = initial_vs_cm_s;
  publish();
}

bool PolicyMailbox::rt_acquire() noexcept {
  if ((middle_.load(std::memory_order_relaxed) & kDirty) == 0) return false;
  front_ = middle_.exchange(front_, std::memory_order_acq_rel) & 3U;
  return true;
}

// ---------------------------------------------------------------------------------------------
// PolicyAgent

PolicyAgent::PolicyAgent(const common::Config& cfg, PolicyMailbox& box,
                         rt::SpscRing<AgentEvent>* ring, const AgentOptions& opt, double diameter_m)
    : box_in_(box),
      ring_(ring),
      opt_(opt),
      box_(SetPointBox::from_config(cfg)),
      meter_(RewardParams::from_config(cfg), diameter_m),
      rng_(opt.seed * 0xD1B54A32D192ED03ULL + 3) {
  box_in_.rt_acquire();  // the policy published before the run
}

void PolicyAgent::rt_restart(const AgentOptions& opt, double diameter_m) noexcept {
  opt_ = opt;
  meter_ = SliceMeter(meter_.params(), diameter_m);
  rng_.reseed(opt.seed * 0xD1B54A32D192ED03ULL + 3);
  have_pending_ = false;
  reward_mark_ = 0;
  steps_mark_ = 0;
  last_obs_ = Obs{};
  last_entropy_ = 0;
  slice_ = 0;
  episode_ = 0;
  if (box_in_.rt_acquire()) {
    stats_.adopted.fetch_add(1, std::memory_order_relaxed);
    episodes_since_adopt_ = 0;
  }
}

control::SetPointSource PolicyAgent::source(control::SetPoints start) noexcept {
  control::SetPointSource s;
  s.fixed = start;
  s.policy = &PolicyAgent::hook;
  s.ctx = this;
  return s;
}

void PolicyAgent::hook(void* self, const control::PolicyObservation& ob,
                       control::SetPoints& sp) noexcept {
  static_cast<PolicyAgent*>(self)->rt_policy(ob, sp);
}

void PolicyAgent::rt_emit(const AgentEvent& e) noexcept {
  if (ring_ == nullptr) return;
  if (!opt_.learning && e.kind == AgentEvent::Kind::kStep) return;  // frozen: episode ends only
  if (!ring_->try_push(e)) stats_.dropped.fetch_add(1, std::memory_order_relaxed);
}

void PolicyAgent::rt_end_episode(const Obs& next, bool terminal, bool faulted,
                                 bool slice_end) noexcept {
  AgentEvent e;
  e.kind = AgentEvent::Kind::kEpisodeEnd;
  e.next_obs = next;
  e.terminal = terminal;
  e.faulted = faulted;
  e.slice_end = slice_end;
  e.slice = slice_;
  e.episode = episode_;
  e.entropy = last_entropy_;
  rt_emit(e);
}

void PolicyAgent::rt_close_pending(bool slice_end) noexcept {
  if (!have_pending_) return;
  if (slice_end && meter_.steps_closed() == steps_mark_ && meter_.rewards_total() == reward_mark_) {
    // The slice ended on the tick the action was taken: it never acted (no cutting row) and
    // earned nothing. (A time-out on that tick still goes to it: the penalty.)
    have_pending_ = false;
    return;
  }
  pending_.reward = meter_.rewards_total() - reward_mark_;
  AgentEvent e;
  e.kind = AgentEvent::Kind::kStep;
  e.step = pending_;
  e.slice = slice_;
  e.episode = episode_;
  e.entropy = last_entropy_;
  rt_emit(e);
  have_pending_ = false;
  stats_.steps.fetch_add(1, std::memory_order_relaxed);
}

void PolicyAgent::rt_policy(const control::PolicyObservation& ob, control::SetPoints& sp) noexcept {
  // The previous step ends here: the rows fed so far are its ticks. (At a slice's first policy
  // tick the meter holds the contact row, which opens this slice's first step.)
  if (!ob.slice_start) {
    meter_.rt_close_step();
    rt_close_pending(false);
  }
  Obs obs = make_observation(ob.vx_mps, ob.vz_mps, ob.fx_n, ob.fz_n, sp.fz_target_n, sp.vs_mps);
  if (ob.episode_start && !ob.slice_start) {
    // A stroke boundary: the episode is truncated, the cut goes on from `obs`.
    rt_end_episode(obs, false, false, false);
  }
  if (ob.episode_start) {
    slice_ = ob.slice;
    episode_ = ob.episode;
    if (box_in_.rt_acquire()) {
      stats_.adopted.fetch_add(1, std::memory_order_relaxed);
      episodes_since_adopt_ = 0;
    }
    const PublishedPolicy& pub = box_in_.rt_current();
    if (pub.trained_episodes + episodes_since_adopt_ < opt_.random_init_episodes) {
      // Exploring from scratch: random initial set-points in the box.
      sp.fz_target_n = rng_.uniform(box_.fz_min_n, box_.fz_max_n);
      sp.vs_mps = rng_.uniform(0.0, box_.vs_max_cm_s) * 0.01;
    } else if (pub.have_initial) {
      sp.fz_target_n = pub.initial_fz_n;
      sp.vs_mps = pub.initial_vs_cm_s * 0.01;
    }
    ++episodes_since_adopt_;
    stats_.episodes.fetch_add(1, std::memory_order_relaxed);
    obs[4] = sp.fz_target_n;
    obs[5] = sp.vs_mps * 100.0;
  }
  // The held slot is the control thread's own; the learner writes the other two.
  ActorPolicy& actor = box_in_.rt_current().actor;
  double logp = 0;
  const int a = actor.rt_act(obs, rng_, opt_.greedy, logp);
  last_entropy_ = actor.entropy();
  stats_.last_entropy.store(last_entropy_, std::memory_order_relaxed);
  const ActionResult r = apply_action(box_, sp.fz_target_n, sp.vs_mps * 100.0, a);
  if (r.limited) stats_.limited.fetch_add(1, std::memory_order_relaxed);
  sp.fz_target_n = r.fz_n;
  sp.vs_mps = r.vs_cm_s * 0.01;
  pending_.obs = obs;
  pending_.action = a;
  pending_.logp = logp;
  pending_.reward = 0;
  have_pending_ = true;
  reward_mark_ = meter_.rewards_total();
  steps_mark_ = meter_.steps_closed();
}

void PolicyAgent::rt_on_row(const log::LogRecord& r) noexcept {
  const bool ended = meter_.rt_add(r);
  if (ended) {
    // The slice is over: its last step (penalty included) closes the last transition, and the
    // episode ends at the board (terminal) or at the time-out (truncated).
    rt_close_pending(true);
    const SliceMetrics& m = meter_.last();
    rt_end_episode(last_obs_, m.cut, m.faulted, true);
  }
  if (r.phase == common::Phase::kCutting) {
    last_obs_ = make_observation(r.tcp_speed[0], r.tcp_speed[2], r.wrench[0], r.wrench[2],
                                 r.target_fz_n, r.target_vs_mps);
  }
}

}  // namespace robocut::learn
