#include "learner.hpp"

#include <sys/eventfd.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <vector>

#include "live_io.hpp"
#include "robocut/common/knife.hpp"
#include "robocut/knife/dataset.hpp"
#include "robocut/knife/features.hpp"
#include "robocut/knife/selection.hpp"
#include "robocut/ur/command_map.hpp"
#include "robocut/ur/register_map.hpp"
#include "robot_link.hpp"

namespace robocut::daemon {

using common::Fault;
using common::Phase;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

/// Knife selection's motion through the control loop's learner ring.
class LoopKnifeMotion final : public knife::KnifeMotion {
 public:
  LoopKnifeMotion(Learner& l, std::uint64_t job) : l_(l), job_(job) {}
  common::Knife knife_down() override {
    return common::knife_down(l_.loop().status().q6_rad).value_or(common::Knife::kSerrated);
  }
  void switch_knife() override {
    ControlRequest r;
    r.kind = RequestKind::kSwitchKnife;
    l_.motion(job_, r, 60);
  }
  void trial_cut(double fz_n, double vs_cm_s, int samples, std::vector<double>& fx,
                 std::vector<double>& fz, std::vector<double>& z) override {
    const TrialRecord t = l_.trial(job_, fz_n, vs_cm_s, samples);
    fx.assign(t.result.fx.begin(), t.result.fx.begin() + t.result.samples);
    fz.assign(t.result.fz.begin(), t.result.fz.begin() + t.result.samples);
    z.assign(t.result.z.begin(), t.result.z.begin() + t.result.samples);
  }

 private:
  Learner& l_;
  std::uint64_t job_;
};

std::string fault_text(Fault f) {
  return "fault " + std::string(common::fault_name(f)) + ": " +
         std::string(common::fault_description(f));
}

}  // namespace

Learner::Learner(Context ctx) : ctx_(ctx) {}

void Learner::start() {
  result_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (result_fd_ < 0) throw IoError("eventfd: " + errno_text(errno));
  run_ = true;
  th_ = std::thread([this] { main(); });
}

void Learner::stop() {
  run_ = false;
  cv_.notify_all();
  if (th_.joinable()) th_.join();
  if (result_fd_ >= 0) {
    ::close(result_fd_);
    result_fd_ = -1;
  }
}

void Learner::post(const LearnerJob& lj) {
  {
    const std::lock_guard<std::mutex> l(mu_);
    jobs_.push_back(lj);
    job_ = lj.job;  // events of this job go to the learner from now on
  }
  cv_.notify_all();
}

void Learner::on_event(const ControlEvent& e) {
  const std::lock_guard<std::mutex> l(mu_);
  if (e.job != 0 && e.job == job_.load()) {
    events_.push_back(e);
    cv_.notify_all();
  }
}

std::deque<LearnerResult> Learner::take_results() {
  std::uint64_t cnt = 0;
  (void)!::read(result_fd_, &cnt, sizeof cnt);
  std::deque<LearnerResult> r;
  const std::lock_guard<std::mutex> l(mu_);
  r.swap(results_);
  return r;
}

bool Learner::wait(std::uint64_t job, std::initializer_list<EventKind> kinds, ControlEvent& out,
                   double timeout_s) {
  std::unique_lock<std::mutex> l(mu_);
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    for (auto it = events_.begin(); it != events_.end(); ++it) {
      if (it->job != job) continue;
      for (auto k : kinds) {
        if (it->kind == k) {
          out = *it;
          events_.erase(it);
          return true;
        }
      }
    }
    if (!run_.load()) return false;
    if (cv_.wait_until(l, until) == std::cv_status::timeout) return false;
  }
}

void Learner::submit(std::uint64_t job, const ControlRequest& r, ControlEvent& e) {
  ControlRequest q = r;
  q.job = job;
  {
    const std::lock_guard<std::mutex> l(mu_);
    std::erase_if(events_, [&](const ControlEvent& x) { return x.job == job; });
  }
  if (!ctx_.loop.submit_learner(q)) throw RefusedError("the control loop's request queue is full");
  if (!wait(job, {EventKind::kAccepted, EventKind::kRefused}, e, 5))
    throw RefusedError("the control loop did not answer");
}

void Learner::motion(std::uint64_t job, const ControlRequest& r, double timeout_s) {
  ControlEvent e;
  submit(job, r, e);
  if (e.kind == EventKind::kRefused) {
    throw RefusedError(e.fault != Fault::kNone
                           ? "refused: fault " + std::string(common::fault_name(e.fault)) +
                                 " is latched; clear it with reset"
                           : std::string("refused: the sequencer is busy"));
  }
  if (!wait(job, {EventKind::kJobDone}, e, timeout_s))
    throw RefusedError("the motion did not finish within " + std::to_string(timeout_s) + " s");
  if (e.fault != Fault::kNone) throw FaultError(e.fault, fault_text(e.fault));
}

TrialRecord Learner::trial(std::uint64_t job, double fz, double vs_cm_s, int samples) {
  ControlRequest r;
  r.kind = RequestKind::kTrialCut;
  r.fz_n = fz;
  r.vs_mps = vs_cm_s * 0.01;
  r.count = samples;
  motion(job, r, 60);
  TrialRecord t;
  // The trial ring is filled before the job's end event: it is there, or it was lost.
  bool got = false;
  while (!got && ctx_.loop.poll_trial(t)) got = t.job == job;
  if (!got) throw RefusedError("the trial cut's samples did not arrive");
  if (t.fault != Fault::kNone || t.result.samples < samples) {
    throw RefusedError("the trial cut ended early (" + std::to_string(t.result.samples) + " of " +
                       std::to_string(samples) + " samples)");
  }
  return t;
}

void Learner::wait_ticks(int n) {
  const auto hb = ctx_.loop.heartbeat();
  for (int i = 0; i < 2000 && ctx_.loop.heartbeat() < hb + static_cast<std::uint64_t>(n); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

LearnerResult Learner::select_knife(const LearnerJob& lj) {
  LearnerResult res;
  res.job = lj.job;
  if (ctx_.model == nullptr) {
    res.code = errc::kUnavailable;
    res.message = "no knife model loaded";
    return res;
  }
  const auto& model = *ctx_.model;
  LoopKnifeMotion motion(*this, lj.job);
  // The paper's knife module (knife/selection.hpp); the SVM runs here, on the learner thread.
  const knife::Selection sel = knife::select_knife(motion, model);
  json trials = json::array();
  for (const auto& t : sel.trials) {
    trials.push_back({{"fz_n", t.set.fz_n},
                      {"vs_cm_s", t.set.vs_cm_s},
                      {"samples", t.samples},
                      {"fx_mean_n", t.features.fx_n},
                      {"fz_mean_n", t.features.fz_n}});
  }
  res.ok = true;
  res.result = {{"trials", trials},
                {"features", sel.features},
                {"decision", sel.prediction.decision},
                {"margin", std::abs(sel.prediction.decision)},
                {"knife", common::knife_name(sel.knife)},
                {"switched", sel.switched},
                {"fruit_knife_turned_down_for_trials", sel.fruit_turned_down_for_trials},
                {"model", model.spec.to_string()}};
  // The chosen knife's pre-trained PPO model: the next cut --policy ppo starts from it.
  const std::string ppath = knife_policy_path(sel.knife);
  try {
    install_policy(read_policy(ppath));
    res.result["policy_model"] = ppath;
  } catch (const Error& e) {
    res.result["policy_model_error"] = e.what();
    spdlog::warn("select-knife: the {} knife's PPO model is not usable: {}",
                 common::knife_name(sel.knife), e.what());
  }
  if (!lj.req.dataset.empty()) {
    const std::string path = ctx_.cfg.paths.model_dir + "/" + lj.req.dataset;
    int rep = 0;
    if (fs::exists(path)) {
      for (const auto& r : knife::Dataset::load(path).rows)
        if (r.food == lj.req.food) rep = std::max(rep, r.rep + 1);
    }
    std::vector<knife::TrialRow> rows;
    for (const auto& t : sel.trials) {
      knife::TrialRow r;
      r.food = lj.req.food;
      r.label = lj.req.label;
      r.rep = rep;
      r.seed = 0;
      r.fz_n = t.set.fz_n;
      r.vs_cm_s = t.set.vs_cm_s;
      r.fx_mean_n = t.features.fx_n;
      r.fz_mean_n = t.features.fz_n;
      r.descent_mm = t.features.descent_mm;
      rows.push_back(r);
    }
    fs::create_directories(ctx_.cfg.paths.model_dir);
    knife::Dataset::append(path, rows);
    res.result["dataset"] = path;
    res.result["dataset_rep"] = rep;
  }
  return res;
}

LearnerResult Learner::trial_cut(const LearnerJob& lj) {
  LearnerResult res;
  res.job = lj.job;
  const double fz = lj.req.fz_n.value_or(-5.0);
  const double vs = lj.req.vs_cm_s.value_or(0.0);
  const int n = lj.req.samples;
  const TrialRecord t = trial(lj.job, fz, vs, n);
  const std::vector<double> fx(t.result.fx.begin(), t.result.fx.begin() + t.result.samples);
  const std::vector<double> fzv(t.result.fz.begin(), t.result.fz.begin() + t.result.samples);
  // The knife model's feature rule on this one trial: the mean over the middle samples.
  knife::FeatureSpec s;
  s.trials = {{fz, vs}};
  s.samples = n;
  s.drop_first = std::min(50, n / 4);
  s.drop_last = std::min(50, n / 4);
  const auto f = knife::trial_features(fx, fzv, s);
  res.result = {{"fz_n", fz},
                {"vs_cm_s", vs},
                {"samples", t.result.samples},
                {"fx_mean_n", f.fx_n},
                {"fz_mean_n", f.fz_n}};
  res.ok = true;
  return res;
}

LearnerResult Learner::recover(const LearnerJob& lj) {
  LearnerResult res;
  res.job = lj.job;
  json steps = json::array();
  const auto refuse = [&](const std::string& why) {
    res.code = errc::kRefused;
    res.message = "reset refused: " + why;
    return res;
  };
  auto& loop = ctx_.loop;
  const auto& cfg = ctx_.cfg;
  // Judge the robot on state newer than the request (a person may have just cleared something).
  wait_ticks(3);
  const Status st = loop.status();
  if (!st.robot_connected || !ctx_.robot.rtde().connected()) {
    steps.push_back("RTDE reconnect (full initialisation)");
    ctx_.io.pause([&loop] { return loop.heartbeat(); });
    try {
      ctx_.robot.rtde().reconnect();
    } catch (...) {
      ctx_.io.resume();
      throw;
    }
    ctx_.io.resume();
    for (int i = 0; i < 200 && !loop.status().robot_connected; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  if (st.fault == Fault::kSensorStale || st.fault == Fault::kSensorStatus) {
    // The stream may have been taken by another client or stopped: ask for it again and wait
    // for samples newer than the request.
    steps.push_back("F/T stream requested again");
    const auto n0 = loop.status().ft_samples;
    ctx_.sensor.restart();
    for (int i = 0; i < 500 && loop.status().ft_samples < n0 + 20; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  // Each safety state has its own rule; a software reset never clears what a person at the cell
  // must clear.
  using common::SafetyState;
  const auto safety = [&] { return ur::safety_state_of(loop.status().safety_mode); };
  switch (safety()) {
    case SafetyState::kNormal:
      break;
    case SafetyState::kReduced:
      if (!cfg.safety.allow_reduced_mode)
        return refuse(
            "the robot is in reduced mode (a safety plane or input): bring it back to normal "
            "mode at the cell, or set safety.allow_reduced_mode = true");
      break;
    case SafetyState::kProtectiveStop: {
      // The controller's own rule: "always inspect cause of protective stop before unlocking".
      // Only a person at the cell may say so.
      if (cfg.safety.protective_stop_ack == "digital_input") {
        const auto bit = std::uint64_t{1} << cfg.safety.protective_stop_ack_input;
        if ((loop.status().digital_in & bit) == 0) {
          return refuse(
              "a protective stop is unlocked only after a person inspected the cell: hold the "
              "acknowledge button (digital input " +
              std::to_string(cfg.safety.protective_stop_ack_input) + ") and reset again");
        }
        steps.push_back("protective stop acknowledged at the cell (digital input " +
                        std::to_string(cfg.safety.protective_stop_ack_input) + ")");
      } else {
        if (!lj.req.protective_stop || lj.uid != 0) {
          return refuse(
              "a protective stop is unlocked only after a person inspected the cell: as root, "
              "robocutctl reset --protective-stop (safety.protective_stop_ack = \"root\")");
        }
        steps.push_back("protective stop acknowledged by root (uid 0, pid " +
                        std::to_string(lj.pid) + ")");
      }
      ctx_.robot.recover_protective_stop([&](const std::string& s) {
        spdlog::info("recovery: {}", s);
        steps.push_back(s);
      });
      // The robot reports NORMAL again before the reset is accepted.
      for (int i = 0; i < 400 && safety() == SafetyState::kProtectiveStop; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      break;
    }
    case SafetyState::kSafeguardStop:
      return refuse(
          "the robot is in a safeguard stop: close or reset the safeguard (light curtain, door, "
          "enabling device) at the cell, then reset");
    case SafetyState::kEmergencyStop:
      return refuse(
          "an emergency stop is pressed: release it, then power the arm on and release the "
          "brakes at the teach pendant, then reset");
    case SafetyState::kFault:
      return refuse(
          "the robot reports a safety fault or violation: read the pendant's log, restart "
          "safety there, power on and release the brakes, then reset");
  }
  if (loop.status().robot_mode != ur::kRobotModeRunning) {
    return refuse("the robot is in mode " + std::to_string(loop.status().robot_mode) +
                  ", not RUNNING: power it on and release the brakes at the teach pendant");
  }
  if (!loop.status().program_running) {
    // Stopped by its input watchdog (the control loop stalled or the link dropped), from the
    // pendant, by a safety stop or an error: send it again and wait for it to report in.
    steps.push_back("control program sent again (it was not running)");
    spdlog::info("recovery: the control program is not running: sending it again");
    ctx_.robot.upload_program();
  }
  ControlRequest r;
  r.kind = RequestKind::kReset;
  ControlEvent e;
  submit(lj.job, r, e);
  if (e.kind == EventKind::kRefused) {
    return refuse("the cause of the fault persists (" +
                  std::string(common::fault_name(loop.status().fault)) + ")");
  }
  // The supervisor checks again on the next ticks: a cause that persists latches again.
  wait_ticks(3);
  const Status after = loop.status();
  if (after.phase == Phase::kFault)
    return refuse("the cause persists (" + fault_text(after.fault) + ")");
  res.ok = true;
  res.result = {{"steps", steps}};
  return res;
}

void Learner::main() {
  pthread_setname_np(pthread_self(), "rc-learner");
  (void)::setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)),
                      ctx_.cfg.threads.learner_nice);
  while (run_.load()) {
    LearnerJob lj;
    {
      std::unique_lock<std::mutex> l(mu_);
      if (jobs_.empty()) {
        if (ctx_.busy) {
          l.unlock();
          busy_work();
          continue;
        }
        cv_.wait_for(l, std::chrono::milliseconds(100));
        continue;
      }
      lj = jobs_.front();
      jobs_.pop_front();
    }
    LearnerResult r;
    try {
      switch (lj.kind) {
        case LearnerJob::kSelectKnife:
          r = select_knife(lj);
          break;
        case LearnerJob::kTrialCut:
          r = trial_cut(lj);
          break;
        case LearnerJob::kRecover:
          r = recover(lj);
          break;
        case LearnerJob::kPolicyCut:
          r = policy_cut(lj);
          break;
        case LearnerJob::kTunedCut:
          r = tuned_cut(lj);
          break;
      }
    } catch (const FaultError& e) {
      r = {lj.job, false, errc::kFault, e.what(), nullptr};
    } catch (const std::exception& e) {
      r = {lj.job, false, errc::kRefused, e.what(), nullptr};
    }
    {
      const std::lock_guard<std::mutex> l(mu_);
      if (job_.load() == lj.job) job_ = 0;
      results_.push_back(std::move(r));
    }
    const std::uint64_t one = 1;
    (void)!::write(result_fd_, &one, sizeof one);
  }
}

/// CPU-bound stand-in for PPO updates (benchmarks: jitter with the learner busy).
void Learner::busy_work() {
  std::vector<double> a(64 * 64, 1.0001), b(64 * 64, 0.9999), c(64 * 64);
  for (int rep = 0; rep < 20; ++rep) {
    for (int i = 0; i < 64; ++i)
      for (int k = 0; k < 64; ++k) {
        const double aik = a[i * 64 + k];
        for (int j = 0; j < 64; ++j) c[i * 64 + j] += aik * b[k * 64 + j];
      }
    a.swap(c);
  }
  busy_iterations_.fetch_add(1);
}

}  // namespace robocut::daemon
