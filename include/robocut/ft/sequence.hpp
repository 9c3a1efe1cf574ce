// Wrap-safe accounting of RDT sequence numbers: loss, reordering and duplicates from
// rdt_sequence (a 64-record window), and a stalled or backward ft_sequence (a device restart or
// a frozen sensor) reported apart from UDP loss. RT-safe.
//
// A record far outside the window (more than 63 behind, or more than kMaxAhead ahead: one
// datagram from a misbehaving or spoofing peer, a device that restarted its counter) is never
// taken as the new reference on its own: it is discarded and counted; only kResyncRun of them in
// sequence make the tracker resynchronise to that stream.
#pragma once

#include <cstdint>

namespace robocut::ft {

struct SequenceStats {
  std::uint64_t received = 0;       ///< records accepted as new
  std::uint64_t lost = 0;           ///< gaps not (yet) filled
  std::uint64_t reordered = 0;      ///< arrived late, after a later record (dropped: too old)
  std::uint64_t duplicated = 0;     ///< seen before
  std::uint64_t ft_stalled = 0;     ///< new record with the same ft_sequence as the last
  std::uint64_t ft_backward = 0;    ///< ft_sequence went backwards
  std::uint64_t restarts = 0;       ///< rdt_sequence restarted at 1 (a new stream)
  std::uint64_t out_of_window = 0;  ///< far outside the window: discarded
  std::uint64_t resyncs = 0;        ///< resynchronised to a consistent run of such records
};

class SequenceTracker {
 public:
  static constexpr std::uint32_t kMaxAhead = 8000;  ///< 1 s of loss at the highest RDT rate
  static constexpr int kResyncRun = 8;              ///< consecutive records to resynchronise
  enum class Verdict { kNew, kDuplicate, kLate, kDiscarded };
  /// A new stream begins (after a start request): the next record sets the reference.
  void reset_stream() noexcept { have_ = false; }
  Verdict rt_update(std::uint32_t rdt_seq, std::uint32_t ft_seq) noexcept;
  [[nodiscard]] const SequenceStats& stats() const noexcept { return s_; }

 private:
  SequenceStats s_;
  bool have_ = false;
  std::uint32_t last_ = 0;
  std::uint32_t last_ft_ = 0;
  std::uint64_t seen_ = 0;  // bit i: rdt sequence (last_ - i) received
  std::uint32_t cand_ = 0;  // the last out-of-window record, and how many in sequence
  int cand_run_ = 0;
};

}  // namespace robocut::ft
