// The learner thread (SCHED_OTHER, niced): the workflows that take many control ticks and may
// think between them. Knife selection (knife::select_knife: trial cuts through the control loop,
// the SVM here), a single trial cut, a cut with the PPO policy (learn::Trainer: the PPO updates
// between the control loop's episodes, policy.cpp) and the recovery after a fault (reconnects,
// the safety state's own rule, the program sent again, the supervisor's reset). Motion goes through
// the control loop's learner ring; the loop's events of the learner's job come back through
// on_event(). Results go to the command thread through a queue and an eventfd.
//
// Thread contract: post()/on_event()/take_results()/current_job() and the policy_ functions from
// the command thread; the jobs run on "rc-learner". The PPO model is the learner thread's; the
// command thread reads or saves it under the policy lock (held by an update, tens of ms).
#pragma once

#include <sys/types.h>

#include <nlohmann/json.hpp>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <initializer_list>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "robocut/common/config.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/fault.hpp"
#include "robocut/common/knife.hpp"
#include "robocut/daemon/api.hpp"
#include "robocut/daemon/control_loop.hpp"
#include "robocut/ft/wrench_source.hpp"
#include "robocut/knife/classifier.hpp"
#include "robocut/learn/model_file.hpp"
#include "robocut/learn/trainer.hpp"

namespace robocut::daemon {

class LiveIo;
class RobotLink;

/// A motion of a learner job ended in a latched fault (the reply's code is "fault").
class FaultError : public Error {
 public:
  FaultError(common::Fault f, const std::string& what) : Error(what), fault_(f) {}
  [[nodiscard]] common::Fault fault() const noexcept { return fault_; }

 private:
  common::Fault fault_;
};

/// The control loop or the robot said no (the reply's code is "refused").
class RefusedError : public Error {
 public:
  using Error::Error;
};

struct LearnerJob {
  enum Kind { kSelectKnife, kTrialCut, kRecover, kPolicyCut, kTunedCut };
  std::uint64_t job = 0;
  Kind kind = kSelectKnife;
  Request req;
  uid_t uid = 0;  ///< who asked (the socket's peer credentials)
  pid_t pid = 0;
};

struct LearnerResult {
  std::uint64_t job = 0;
  bool ok = false;
  std::string code, message;
  nlohmann::json result;
};

class Learner {
 public:
  struct Context {
    const common::Config& cfg;
    ControlLoop& loop;
    LiveIo& io;
    RobotLink& robot;
    ft::WrenchSource& sensor;
    const knife::KnifeModel* model;  ///< null: select_knife is unavailable
    bool busy = false;  ///< benchmark: spin a CPU-bound stand-in for PPO updates when idle
  };
  explicit Learner(Context ctx);
  ~Learner() { stop(); }
  Learner(const Learner&) = delete;
  Learner& operator=(const Learner&) = delete;

  void start();
  void stop();
  /// Queue a job; the control loop's events of `lj.job` go to it from now on.
  void post(const LearnerJob& lj);
  /// A control-loop event (every one; the learner keeps those of its job).
  void on_event(const ControlEvent& e);
  /// Finished jobs, oldest first.
  std::deque<LearnerResult> take_results();
  /// Readable when results are waiting (for the command loop's poll).
  [[nodiscard]] int result_fd() const noexcept { return result_fd_; }
  [[nodiscard]] std::uint64_t current_job() const noexcept { return job_.load(); }
  [[nodiscard]] std::uint64_t busy_iterations() const noexcept { return busy_iterations_.load(); }

  // ---- the PPO model (policy.cpp)
  /// What the daemon holds: its file, knife, counters, the last episode's update (status). A
  /// snapshot taken at every change: it never waits for an update in progress.
  [[nodiscard]] nlohmann::json policy_json() const;
  /// Write the model (with its optimiser state) to `path`; the reply's fields. Throws Error.
  /// Waits for an update in progress (tens of ms: an explicit request, not the status path).
  nlohmann::json save_policy(const std::string& path);
  /// Episode events of a PPO cut, for the subscribers, oldest first.
  std::deque<nlohmann::json> take_policy_events();

 private:
  void main();
  void busy_work();
  LearnerResult select_knife(const LearnerJob& lj);
  LearnerResult trial_cut(const LearnerJob& lj);
  LearnerResult recover(const LearnerJob& lj);
  LearnerResult policy_cut(const LearnerJob& lj);
  LearnerResult tuned_cut(const LearnerJob& lj);  // tuned.cpp
  /// The knife that is down, or nothing with `res` set to the refusal (a cut needs one down).
  std::optional<common::Knife> knife_down_for_cut(LearnerResult& res) const;
  /// A model file, parsed (learner thread). Throws what load_model throws.
  struct LoadedPolicy {
    std::unique_ptr<learn::Ppo> ppo;
    learn::ModelInfo info;
    std::string file;
  };
  [[nodiscard]] LoadedPolicy read_policy(const std::string& path) const;
  /// Hold `p` from now on (learner thread).
  void install_policy(LoadedPolicy p);
  /// The pre-trained model of knife `k` (paths.fruit_policy / paths.serrated_policy).
  [[nodiscard]] std::string knife_policy_path(common::Knife k) const;
  /// One episode from the trainer: the status, a subscriber event, the save after a slice.
  void on_episode(const LearnerJob& lj, const learn::EpisodeRecord& rec, nlohmann::json& curve);
  /// The status of the model held (policy_mu_ held), and its copy for policy_json().
  [[nodiscard]] nlohmann::json policy_json_locked() const;
  void snapshot_policy_locked();
  bool wait(std::uint64_t job, std::initializer_list<EventKind> kinds, ControlEvent& out,
            double timeout_s);
  void submit(std::uint64_t job, const ControlRequest& r, ControlEvent& accepted);
  void wait_ticks(int n);

 public:  // for the knife-motion adapter (learner.cpp)
  /// One motion; throws RefusedError or FaultError with the reason.
  void motion(std::uint64_t job, const ControlRequest& r, double timeout_s);
  /// One trial cut; its samples.
  TrialRecord trial(std::uint64_t job, double fz_n, double vs_cm_s, int samples);
  ControlLoop& loop() noexcept { return ctx_.loop; }

 private:
  Context ctx_;
  std::thread th_;
  std::atomic<bool> run_{false};
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<LearnerJob> jobs_;
  std::deque<ControlEvent> events_;
  std::deque<LearnerResult> results_;
  int result_fd_ = -1;
  std::atomic<std::uint64_t> job_{0};
  std::atomic<std::uint64_t> busy_iterations_{0};

  // The PPO model: written by the learner thread, read by the command thread, under policy_mu_.
  mutable std::mutex policy_mu_;
  std::unique_ptr<learn::Ppo> ppo_;
  learn::ModelInfo info_;
  std::string policy_file_, saved_file_, policy_error_;
  std::int64_t policy_saves_ = 0, policy_updates_ = 0, policy_slices_ = 0;
  bool policy_running_ = false, policy_learning_ = false;
  std::uint64_t policy_job_ = 0;
  learn::EpisodeRecord last_episode_;
  bool have_episode_ = false;
  std::deque<nlohmann::json> policy_events_;  // under mu_
  mutable std::mutex snap_mu_;  // held only to copy the snapshot, never during an update
  nlohmann::json policy_snapshot_ = {{"loaded", false}};
};

}  // namespace robocut::daemon
