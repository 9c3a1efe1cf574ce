// The PPO policy on the control thread, the same object in the daemon and in lockstep.
//
// PolicyAgent plugs into the sequencer as its SetPointSource: at each policy tick (10 Hz, and the
// first tick of every episode) it builds the observation, closes the previous step in its reward
// meter (learn/metrics.hpp: the same meter a session log is measured with), pairs that reward with
// the previous action, samples the next action from the actor and moves the set-points. Finished
// transitions and episode ends go to the learner through an SPSC ring. At the start of an episode
// it adopts the newest weights the learner published (a triple buffer: no torn read, and when an
// update is late it keeps the policy it has and never waits), with the learner's initial set-points
// for that episode (random for the first episodes of a model trained from scratch).
//
// Thread contract: rt_ members and the hook on the control thread, allocation-free; PolicyMailbox
// publish side on the learner thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>

#include "robocut/common/config.hpp"
#include "robocut/control/sequencer.hpp"
#include "robocut/learn/metrics.hpp"
#include "robocut/learn/ppo.hpp"
#include "robocut/log/session_log.hpp"
#include "robocut/rt/spsc_ring.hpp"

namespace robocut::learn {

/// What the learner publishes with a set of weights.
struct PublishedPolicy {
  explicit PublishedPolicy(const common::LearnConfig& cfg) : actor(cfg) {}
  ActorPolicy actor;
  std::int64_t trained_episodes = 0;  ///< Ppo::episodes when published
  bool have_initial = false;          ///< the initial value selector's choice is valid
  double initial_fz_n = -30, initial_vs_cm_s = 0;
  std::uint64_t version = 0;
};

/// Triple buffer of PublishedPolicy: one writer (learner), one reader (control thread).
class PolicyMailbox {
 public:
  explicit PolicyMailbox(const common::LearnConfig& cfg);
  /// Learner: the slot to fill, then publish().
  PublishedPolicy& write_slot() noexcept { return *slots_[back_]; }
  void publish() noexcept;
  /// Learner: publish `ppo`'s actor and normalisation, its episode count and the initial
  /// set-points for the next episodes (`have_initial` false: none chosen yet).
  void publish_from(const Ppo& ppo, bool have_initial = false, double initial_fz_n = -30,
                    double initial_vs_cm_s = 0);
  /// Control thread: take the newest published slot if there is one (true). RT-safe.
  bool rt_acquire() noexcept;
  /// Control thread: the slot it holds (its own until the next rt_acquire()).
  [[nodiscard]] PublishedPolicy& rt_current() noexcept { return *slots_[front_]; }
  [[nodiscard]] std::uint64_t published() const noexcept {
    return published_.load(std::memory_order_relaxed);
  }

 private:
  static constexpr unsigned kDirty = 4;
  std::unique_ptr<PublishedPolicy> slots_[3];
  unsigned back_ = 0, front_ = 1;
  std::atomic<unsigned> middle_{2};
  std::atomic<std::uint64_t> published_{0};
};

/// One record from the agent to the learner.
struct AgentEvent {
  enum class Kind : std::uint8_t { kStep, kEpisodeEnd };
  Kind kind = Kind::kStep;
  Transition step;         ///< kStep
  Obs next_obs{};          ///< kEpisodeEnd: the state after the last step
  bool terminal = false;   ///< kEpisodeEnd: at the board
  bool faulted = false;    ///< kEpisodeEnd: the slice ended in a fault (the learner drops it)
  bool slice_end = false;  ///< kEpisodeEnd: the last episode of its slice
  std::int32_t slice = 0, episode = 0;
  double entropy = 0;  ///< of the action distribution at the last step
};

struct AgentOptions {
  bool learning = true;  ///< send transitions (false: only episode ends, for the selector)
  bool greedy = false;   ///< take the most probable action instead of sampling
  int random_init_episodes = 5;
  std::uint64_t seed = 1;
};

/// What the control thread tells the world about the agent (relaxed atomics, read anywhere).
struct AgentStats {
  std::atomic<std::int64_t> steps{0}, episodes{0}, adopted{0}, dropped{0}, limited{0};
  std::atomic<double> last_entropy{0};
};

class PolicyAgent {
 public:
  /// `ring` may be null (no learner: a frozen run that also needs no initial-value refresh).
  PolicyAgent(const common::Config& cfg, PolicyMailbox& box, rt::SpscRing<AgentEvent>* ring,
              const AgentOptions& opt, double diameter_m = 0);

  /// Start over for another cut (the daemon keeps one agent): options, a fresh reward meter and
  /// generator, nothing pending, the newest published policy taken. RT-safe.
  void rt_restart(const AgentOptions& opt, double diameter_m = 0) noexcept;
  /// The sequencer's set-point source; `start` = the set-points before the first policy tick.
  control::SetPointSource source(control::SetPoints start) noexcept;
  /// Every control tick's log row, after the tick. RT-safe.
  void rt_on_row(const log::LogRecord& r) noexcept;

  [[nodiscard]] const AgentStats& stats() const noexcept { return stats_; }
  [[nodiscard]] const SliceMeter& meter() const noexcept { return meter_; }
  [[nodiscard]] const SetPointBox& box() const noexcept { return box_; }

 private:
  static void hook(void* self, const control::PolicyObservation& ob,
                   control::SetPoints& sp) noexcept;
  void rt_policy(const control::PolicyObservation& ob, control::SetPoints& sp) noexcept;
  void rt_emit(const AgentEvent& e) noexcept;
  void rt_close_pending(bool slice_end) noexcept;
  void rt_end_episode(const Obs& next, bool terminal, bool faulted, bool slice_end) noexcept;

  PolicyMailbox& box_in_;
  rt::SpscRing<AgentEvent>* ring_;
  AgentOptions opt_;
  SetPointBox box_;
  SliceMeter meter_;
  common::Rng rng_;
  AgentStats stats_;
  std::int64_t episodes_since_adopt_ = 0;  // episodes started on the policy held
  bool have_pending_ = false;
  Transition pending_;            // the last action, waiting for its step's reward
  double reward_mark_ = 0;        // meter's rewards_total() when it was taken
  std::uint64_t steps_mark_ = 0;  // and its steps_closed()
  Obs last_obs_{};                // of the last cutting row
  double last_entropy_ = 0;
  std::int32_t slice_ = 0, episode_ = 0;
};

}  // namespace robocut::learn
