// The learner's side of the PPO hand-off, the same object in the daemon's learner thread and in
// lockstep training: it takes the agent's events off the SPSC ring, assembles episodes, runs one
// PPO update after each (unless frozen), lets the initial value selector choose the set-points of
// the next episodes and publishes the new weights through the triple buffer.
//
// Thread contract: every member on the learner's thread (in lockstep, between control ticks).
// Allocates (the update does).
#pragma once

#include <cstdint>

#include "robocut/common/config.hpp"
#include "robocut/learn/agent.hpp"
#include "robocut/learn/ppo.hpp"

namespace robocut::learn {

/// One finished episode as the learner saw it.
struct EpisodeRecord {
  int slice = 0, episode = 0;
  int steps = 0;
  double episode_return = 0;
  double entropy = 0;  ///< mean policy entropy over the episode's steps
  bool terminal = false;
  bool slice_end = false;  ///< the last episode of its slice
  bool faulted = false;    ///< its slice ended in a fault (not trained on)
  bool updated = false;    ///< a PPO update ran on it
  UpdateStats update;
  double next_fz_n = 0, next_vs_cm_s = 0;  ///< initial set-points published for later episodes
};

class Trainer {
 public:
  /// `learning` false: a frozen run (no updates; the selector still picks initial set-points).
  Trainer(const common::Config& cfg, Ppo& ppo, PolicyMailbox& box, bool learning);

  /// Publish the policy before a run. A model past its random episodes starts from the critic's
  /// choice for a knife just in contact with the food; one from scratch from random set-points.
  void publish_start();
  /// One event from the agent; true when it ended an episode (then last() holds it).
  bool consume(const AgentEvent& e);
  [[nodiscard]] const EpisodeRecord& last() const noexcept { return last_; }
  [[nodiscard]] std::int64_t updates() const noexcept { return updates_; }
  [[nodiscard]] bool learning() const noexcept { return learning_; }
  /// The state the initial value selector last evaluated the critic at: where the next episode
  /// starts. After a stroke boundary that is where the last episode ended; before the first
  /// slice and after every slice it is contact_state(), not the knife pressing on the board.
  [[nodiscard]] const Obs& selector_state() const noexcept { return selector_at_; }
  /// The state a slice starts in, as the sequencer hands it over: descending at
  /// [control] approach_speed_mps, not sawing, pressing [control] contact_force_n, set-points
  /// zero (the selector fills them in).
  [[nodiscard]] const Obs& contact_state() const noexcept { return contact_; }
  Ppo& ppo() noexcept { return ppo_; }

 private:
  void publish_after(const Obs& at);
  Ppo& ppo_;
  PolicyMailbox& box_;
  SetPointBox sp_box_;
  int random_init_;
  bool learning_;
  Episode ep_;
  double ent_sum_ = 0;
  Obs contact_{};
  Obs selector_at_{};
  EpisodeRecord last_;
  std::int64_t updates_ = 0;
};

}  // namespace robocut::learn
