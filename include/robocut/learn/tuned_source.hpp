// The set-point source of a tuned cut: constant set-points per slice, chosen between slices by
// the few-trial tuner (learn/tuner.hpp) on another thread.
//
// The tuner publishes the next point into a latest-value slot while the arm retracts and
// advances; the control thread takes the newest point at the first policy tick of each slice
// and holds it for the whole slice, and records which publication it cut with, so the learner
// credits each slice's result to the point actually cut (a late publication is cut on the next
// slice, never half-way through one).
//
// Thread contract: publish() on one thread (the learner's); source(), the hook and
// rt_last_taken() on the control thread (RT-safe: no allocation, no locks).
#pragma once

#include <atomic>
#include <cstdint>

#include "robocut/control/sequencer.hpp"
#include "robocut/rt/latest_slot.hpp"

namespace robocut::learn {

struct TunedPoint {
  double fz_n = -30, vs_cm_s = 0;
  std::uint64_t id = 0;  ///< the publisher's number for it
};

class TunedSource {
 public:
  /// Learner thread: the point for the next slice.
  void publish(const TunedPoint& p) noexcept { slot_.write(p); }
  /// Control thread: the sequencer's source, starting from `start` (also the point cut when
  /// nothing was published since this call).
  control::SetPointSource source(const TunedPoint& start) noexcept {
    start_ = start;
    base_ = slot_.version();  // a point published for an earlier cut is not this cut's
    taken_.store(start.id, std::memory_order_relaxed);
    control::SetPointSource s;
    s.fixed = {start.fz_n, start.vs_cm_s * 0.01};
    s.policy = &TunedSource::hook;
    s.ctx = this;
    return s;
  }
  /// The id of the point the running (or last) slice was cut with. Any thread.
  [[nodiscard]] std::uint64_t last_taken() const noexcept {
    return taken_.load(std::memory_order_relaxed);
  }

 private:
  static void hook(void* self, const control::PolicyObservation& ob,
                   control::SetPoints& sp) noexcept {
    auto* t = static_cast<TunedSource*>(self);
    if (!ob.slice_start) return;  // constant within a slice
    TunedPoint p = t->start_;
    const std::int64_t v = t->slot_.read(p);
    if (v <= 0 || static_cast<std::uint64_t>(v) <= t->base_) p = t->start_;
    sp.fz_target_n = p.fz_n;
    sp.vs_mps = p.vs_cm_s * 0.01;
    t->taken_.store(p.id, std::memory_order_relaxed);
  }

  rt::LatestSlot<TunedPoint> slot_;
  TunedPoint start_;
  std::uint64_t base_ = 0;
  std::atomic<std::uint64_t> taken_{0};
};

}  // namespace robocut::learn
