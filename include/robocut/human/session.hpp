// The human rig's force side and the evaluation: recording the handle F/T stream with the
// daemon's drivers, synchronising it with the video by a tap on the board, and the same reward,
// R, CE and CR as the robot (learn::SliceMeter) per slice (docs/human-evaluation.md).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "robocut/common/config.hpp"
#include "robocut/human/tracking.hpp"
#include "robocut/learn/metrics.hpp"

namespace robocut::human {

struct RecordOptions {
  int tare_samples = 0;            ///< 0: no tare (the header says so)
  double max_s = 0;                ///< stop after this long (0: until `stop`)
  std::uint64_t max_samples = 0;   ///< stop after this many (0: until `stop`)
  double no_data_timeout_s = 3.0;  ///< no sample for this long: IoError
};

struct RecordStats {
  std::uint64_t samples = 0;
  std::uint64_t sequence_gaps = 0;  ///< samples the sequence numbers say were lost
  double seconds = 0;               ///< sensor time of the last sample
  double rate_hz = 0;
};

/// Record the configured sensor (cfg.sensor: Net F/T over UDP or ATI CAN, the daemon's drivers)
/// into a session log at `out` (robocut-session v3 with the raw wrench; time = the samples'
/// stamps from the first one) until `stop` or a limit. `progress` about once a second.
/// Throws IoError (no samples, the stream stopped, disk).
RecordStats record_ft(const common::SensorConfig& cfg, const std::string& out,
                      const RecordOptions& o, const std::atomic<bool>& stop,
                      const std::function<void(const RecordStats&)>& progress = {});

/// The handle forces of a recording.
struct FtTrace {
  std::vector<double> t, fx, fz;
};
/// Throws what the session log reader throws; InsufficientDataError for a log without rows.
FtTrace load_ft(const std::string& path);

struct TapOptions {
  double force_n = 10.0;    ///< |Fz| that marks the tap
  double max_s = 0.25;      ///< a press longer than this is not a tap
  double speed_m_s = 0.05;  ///< the knife comes down at least this fast ...
  double still_mm = 0.6;    ///< ... and then moves less than this per frame
};
/// The tap's time in the F/T log (the first short |Fz| spike). Throws InsufficientDataError if
/// none.
double find_tap_ft(const FtTrace& ft, const TapOptions& o);
/// The tap's time in a calibrated track (a fast descent that stops; sub-frame).
/// InsufficientDataError if none, UsageError for an uncalibrated track.
double find_tap_track(const Track& t, const TapOptions& o);

struct EvalOptions {
  double offset_s =
      std::numeric_limits<double>::quiet_NaN();  ///< t_ft = t_video + offset; NaN: tap
  TapOptions tap;
  double diameter_m = 0;       ///< for CR
  double contact_n = 2.0;      ///< pressing force that starts a slice
  double min_depth_m = 0.005;  ///< a contact that cuts less is not a slice (the tap)
  double board_tol_m = 0.001;  ///< the slice ends once the tip is this close to its lowest point
  double max_gap_s = 0.1;      ///< longest run of undetected frames bridged by interpolation
  double rate_hz = 100.0;      ///< the robot's control rate: rows and policy steps as on the arm
  learn::RewardParams reward;
};

struct HumanSlice {
  int index = 0;
  double t0_s = 0, t1_s = 0;  ///< F/T time
  bool measured = false;
  std::string excluded;  ///< why not measured
  learn::SliceMetrics m;
};

struct HumanSession {
  double offset_s = 0;
  std::string offset_source;  ///< "tap" or "given"
  double tap_ft_s = 0, tap_video_s = 0;
  int rows = 0;
  std::vector<HumanSlice> slices;
};

/// Slices of a synchronised session and their metrics. Throws UsageError for an uncalibrated
/// track, InsufficientDataError for no tag, no overlap with the F/T log or no slice.
HumanSession evaluate(const Track& t, const FtTrace& ft, const EvalOptions& o);

/// The results file ("robocut-human-results/1", what robocut-eval paper --human reads): this
/// session added to `previous` (null or an earlier file: its sessions are kept and every food's
/// figures are pooled again over all measured slices). `example`: the data are rendered or
/// synthetic, not people (kept once set; robocut-eval marks every cell it fills).
nlohmann::json results_json(const nlohmann::json& previous, const HumanSession& s,
                            const std::string& food, const std::string& subject,
                            const nlohmann::json& inputs, const std::string& source_note,
                            bool example = false);

}  // namespace robocut::human
