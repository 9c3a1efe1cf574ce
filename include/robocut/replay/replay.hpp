// Replay: a recorded session log fed to the same control step (sequencer + safety + controller)
// on the virtual clock; its outputs are compared with the recorded ones row by row.
//
// The log holds every input of the step (measured forces, TCP, wrist 3, motion_done) except the
// data ages and the robot's mode words: a fault the log shows but the replay cannot produce from
// its inputs (sensor_stale, protective_stop, ...) is latched at the recorded tick and reported
// as injected. Requests are recovered from the phase sequence (home, trial cut with the recorded
// set-points and length, cut with the recorded set-points and slice count, knife switch, reset).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "robocut/common/config.hpp"
#include "robocut/control/sequencer.hpp"
#include "robocut/learn/metrics.hpp"
#include "robocut/log/session_log.hpp"
#include "robocut/replay/cell_metadata.hpp"

namespace robocut::replay {

struct ReplayOptions {
  double command_tolerance_mps = 1e-4;  ///< |recorded - replayed| velocity above this diverges
  double target_tolerance_n = 1e-3;
  int max_divergences = 20;  ///< first divergences kept in the report
};

struct ReplayDivergence {
  std::uint64_t row = 0;  ///< data row (1 = first); 0: a slice's outcome, not one row
  double t_s = 0;
  std::string what;
};

/// One slice, as the log recorded it and as the replay reproduced it. The two metrics are the
/// paper's (learn::SliceMeter, docs/metrics.md) over the same rows: the recorded ones over the
/// log as written, the replayed ones over the recorded inputs with the replay's phases, flags
/// and commands, so an outcome, time or reward the replay would not reproduce shows.
struct ReplaySlice {
  int index = 0;
  bool have_recorded = false, have_replayed = false;
  learn::SliceMetrics recorded;   ///< from the log's rows (a trailing one may be `unfinished`)
  learn::SliceMetrics replayed;   ///< from the replayed rows
  control::SliceStats sequencer;  ///< the replayed sequencer's own account (time to the board)
};

struct ReplayReport {
  std::string path;
  std::uint64_t rows = 0;
  std::uint64_t phase_mismatches = 0;
  std::uint64_t command_mismatches = 0;  ///< rows with a velocity beyond the tolerance
  std::uint64_t target_mismatches = 0;
  std::uint64_t outcome_mismatches = 0;  ///< slices whose outcome differs (or exists on one side)
  double max_cmd_diff_mps = 0;
  double max_target_diff_n = 0;
  std::vector<std::string> requests;         ///< recovered from the log, in order
  std::vector<std::string> injected_faults;  ///< recorded faults the inputs cannot reproduce
  std::vector<ReplaySlice> slices;
  std::vector<ReplayDivergence> divergences;
  [[nodiscard]] bool diverged() const {
    return phase_mismatches + command_mismatches + target_mismatches + outcome_mismatches > 0;
  }
};

/// Replay `log_path` with the controller, safety and sequencer settings of `cfg`. The cell
/// geometry comes from the log's metadata (read_cell_geometry), else from cfg.cell.
/// Throws IoError / FormatError for an unreadable or malformed log.
ReplayReport replay_session(const std::string& log_path, const common::Config& cfg,
                            const ReplayOptions& opt = {});

}  // namespace robocut::replay
