#include "robocut/ft/file_player.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "robocut/common/clock.hpp"
#include "robocut/common/error.hpp"
#include "robocut/rt/counter.hpp"

namespace robocut::ft {

RecordingTiming RecordingTiming::of(const RecordedWrenches& r) {
  RecordingTiming t;
  t.samples = r.samples.size();
  if (t.samples < 2) return t;
  std::vector<double> dt;
  dt.reserve(t.samples - 1);
  for (std::size_t i = 1; i < t.samples; ++i)
    dt.push_back(static_cast<double>(r.samples[i].t_ns - r.samples[i - 1].t_ns) * 1e-9);
  t.span_s = static_cast<double>(r.samples.back().t_ns - r.samples.front().t_ns) * 1e-9;
  t.rate_hz = t.span_s > 0 ? static_cast<double>(t.samples - 1) / t.span_s : 0;
  std::vector<double> sorted = dt;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2),
                   sorted.end());
  t.median_dt_s = sorted[sorted.size() / 2];
  t.max_dt_s = *std::max_element(dt.begin(), dt.end());
  for (const double d : dt)
    if (d > 3 * t.median_dt_s) ++t.gaps;
  return t;
}

FilePlayerSource::FilePlayerSource(RecordedWrenches data, bool loop, const rt::RtThreadSpec* thread)
    : d_(std::move(data)), timing_(RecordingTiming::of(d_)), loop_(loop) {
  if (d_.samples.size() < 2 || timing_.span_s <= 0 || timing_.median_dt_s <= 0) {
    throw FormatError("the F/T recording has " + std::to_string(d_.samples.size()) +
                      " usable samples (" + std::to_string(d_.rejected_rows) + " rows rejected, " +
                      std::to_string(d_.out_of_order) +
                      " out of order) and no time span to play: nothing to stream");
  }
  if (thread != nullptr) thread_spec_ = *thread;
}

FilePlayerSource::~FilePlayerSource() { stop(); }

void FilePlayerSource::set_gravity(const GravityModel& g,
                                   const rt::LatestSlot<Rotation>* orientation) {
  cond_.set_gravity(g);
  orientation_ = orientation;
}

void FilePlayerSource::start() {
  if (running_.exchange(true)) return;
  finished_ = false;
  if (thread_spec_) {
    th_ = rt::start_rt_thread(*thread_spec_, [this] { run(); });
  } else {
    th_ = std::thread([this] { run(); });
  }
}

void FilePlayerSource::stop() {
  running_ = false;
  if (th_.joinable()) th_.join();
}

void FilePlayerSource::run() {
  common::MonotonicClock clock;
  const common::TimeNs t0 = clock.now_ns();
  // A lap lasts the file's span plus one median interval: the first sample follows the last.
  const auto lap_ns =
      static_cast<common::TimeNs>(std::llround((timing_.span_s + timing_.median_dt_s) * 1e9));
  std::uint32_t seq = 0;
  std::uint64_t lap = 0;
  std::size_t i = 0;
  Rotation r_bs;
  common::TimeNs rate_t0 = t0;
  std::uint64_t rate_n = 0;
  bool have_rate = false;
  const common::TimeNs first = d_.samples.front().t_ns;
  while (running_.load()) {
    if (i >= d_.samples.size()) {
      if (!loop_) {
        finished_ = true;
        // The sensor has gone quiet: nothing more is sent until stop().
        while (running_.load()) clock.sleep_until(clock.now_ns() + 20 * common::kNsPerMs);
        break;
      }
      i = 0;
      ++lap;
      laps_.store(lap);
    }
    const common::TimeNs due =
        t0 + static_cast<common::TimeNs>(lap) * lap_ns + (d_.samples[i].t_ns - first);
    // Sleep in slices: a long gap in the recording must not hold stop() up.
    for (common::TimeNs now = clock.now_ns(); now < due && running_.load(); now = clock.now_ns())
      clock.sleep_until(std::min(due, now + 50 * common::kNsPerMs));
    if (!running_.load()) break;
    if (i > 0 && static_cast<double>(d_.samples[i].t_ns - d_.samples[i - 1].t_ns) * 1e-9 >
                     3 * timing_.median_dt_s)
      rt::bump(gaps_);  // a gap in the recording: the stream is quiet as long as it was
    FtSample s = d_.samples[i++];
    s.t_ns = clock.now_ns();  // when the host got it, as a reader thread stamps a datagram
    s.sequence = ++seq;
    const bool oriented = orientation_ != nullptr && orientation_->version() > 0;
    if (oriented && cond_.has_gravity()) (void)orientation_->read(r_bs);
    const Eigen::Matrix3d r = r_bs.matrix();
    if (cond_.rt_condition(s.raw, oriented ? &r : nullptr, s.comp)) {
      slot_.write(s);
      ring_.try_push(s);
      rt::bump(sent_);
      ++rate_n;
    }
    const common::TimeNs now = clock.now_ns();
    if (now - rate_t0 >= (have_rate ? common::kNsPerS : common::kNsPerS / 4)) {
      measured_hz_.store(static_cast<double>(rate_n) * 1e9 / static_cast<double>(now - rate_t0),
                         std::memory_order_relaxed);
      rate_estimates_.fetch_add(1, std::memory_order_release);
      rate_t0 = now;
      rate_n = 0;
      have_rate = true;
    }
  }
}

FtStats FilePlayerSource::stats() const {
  FtStats s;
  s.received = sent_.load();
  s.rejected = d_.rejected_rows + cond_.rejected();
  s.reordered = d_.out_of_order;
  s.lost = gaps_.load();
  s.unoriented = cond_.unoriented();
  s.tares = cond_.tares();
  s.rate_hz = measured_hz_.load(std::memory_order_relaxed);
  s.rate_estimates = rate_estimates_.load(std::memory_order_acquire);
  return s;
}

}  // namespace robocut::ft
