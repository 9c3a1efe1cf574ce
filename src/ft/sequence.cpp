#include "robocut/ft/sequence.hpp"

namespace robocut::ft {

SequenceTracker::Verdict SequenceTracker::rt_update(std::uint32_t seq, std::uint32_t ft) noexcept {
  // A new request restarts rdt_sequence at 1; the natural successor of 0 (after a wrap) is not
  // a restart.
  if (!have_ || (seq == 1 && last_ != 0)) {
    if (have_) ++s_.restarts;
    have_ = true;
    cand_run_ = 0;
    last_ = seq;
    last_ft_ = ft;
    seen_ = 1;
    ++s_.received;
    return Verdict::kNew;
  }
  const auto d = static_cast<std::int32_t>(seq - last_);  // wrap-safe
  if (d > static_cast<std::int32_t>(kMaxAhead) || d <= -64) {
    // Far outside: one such record is not a reason to move the window; a run of them is.
    ++s_.out_of_window;
    cand_run_ = cand_run_ > 0 && seq == cand_ + 1 ? cand_run_ + 1 : 1;
    cand_ = seq;
    if (cand_run_ < kResyncRun) return Verdict::kDiscarded;
    ++s_.resyncs;
    cand_run_ = 0;
    last_ = seq;
    last_ft_ = ft;
    seen_ = 1;
    ++s_.received;
    return Verdict::kNew;
  }
  cand_run_ = 0;
  if (d > 0) {
    s_.lost += static_cast<std::uint64_t>(d - 1);
    seen_ = d >= 64 ? 1 : ((seen_ << d) | 1);
    last_ = seq;
    const auto dft = static_cast<std::int32_t>(ft - last_ft_);
    if (dft == 0) ++s_.ft_stalled;
    if (dft < 0) ++s_.ft_backward;
    last_ft_ = ft;
    ++s_.received;
    return Verdict::kNew;
  }
  const auto back = static_cast<std::uint32_t>(-d);
  if (back < 64 && (seen_ & (1ULL << back)) != 0) {
    ++s_.duplicated;
    return Verdict::kDuplicate;
  }
  seen_ |= 1ULL << back;  // a counted loss was only late
  if (s_.lost > 0) --s_.lost;
  ++s_.reordered;
  return Verdict::kLate;
}

}  // namespace robocut::ft
