// Lockstep driver: the plant (1 kHz) and the controller (control rate) advance together on a
// virtual clock in one thread, with no sleeps and no sockets. The measurement path is the one the
// daemon uses: tare in free air, rotation into the task frame, Butterworth low-pass, decimation.
#pragma once

#include <string>
#include <vector>

#include "robocut/common/config.hpp"
#include "robocut/control/cutting_controller.hpp"
#include "robocut/ft/butterworth.hpp"
#include "robocut/log/session_log.hpp"
#include "robocut/sim/plant.hpp"

namespace robocut::sim {

struct SliceSpec {
  std::string food;
  KnifeId knife = KnifeId::kFruit;
  double fz_n = -15.0;         ///< target force Fz~ [N]
  double vs_cm_s = 1.0;        ///< sawing speed Vs~ [cm/s]
  std::uint64_t seed = 1;      ///< food sample, heterogeneity and sensor noise
  int slice_index = 0;         ///< which cross-section of the sample (new toughness field)
  bool randomise = true;       ///< per-sample variability on
  double timeout_s = 10.0;     ///< a slice not complete by then is "stuck" (paper: 10 s)
  double start_gap_m = 0.002;  ///< edge this far above the food at the start
  int max_control_ticks = 0;   ///< > 0: halt after this many ticks (trial cut: 200)
  double post_cut_s = 0.25;    ///< keep pressing after completion (board contact in the trace)
};

/// A measured sample at the control rate (task frame: pressing down reads negative).
struct ForceSample {
  double t_s, fx_n, fz_n;
};

struct SliceResult {
  bool cut = false;      ///< completed within the time-out
  bool halted = false;   ///< stopped by max_control_ticks
  double time_s = 0;     ///< to completion (or to the end)
  double work_x_j = 0;   ///< E^x = sum Fx dx (measured force, TCP motion)
  double work_z_j = 0;   ///< E^z = sum Fz dz
  double energy_j = 0;   ///< |E^x| + |E^z|
  double peak_fz_n = 0;  ///< max |Fz| measured
  double peak_fx_n = 0;  ///< max |Fx| measured
  double crack_m = 0;    ///< crack depth reached
  double height_m = 0;   ///< food height (cut depth)
  double descent_m = 0;  ///< TCP descent from first contact to the end
  int control_ticks = 0;
  std::vector<ForceSample> samples;  ///< every control tick (filled when requested)
  std::string log_error;             ///< non-empty if writing the log failed (the cut went on)
};

struct SliceOptions {
  log::SessionLogWriter* log = nullptr;  ///< write every control tick here
  bool keep_samples = false;
};

/// One slice in progress. The constructor does all allocation (plant, food sample, tare); after
/// that rt_tick() advances one control period (physics steps + one controller step) without
/// allocating, unless SliceOptions asks for a log or kept samples.
class SliceRunner {
 public:
  SliceRunner(const FoodLibrary& foods, const KnifeLibrary& knives, const common::Config& cfg,
              const PlantConfig& plant_cfg, const SliceSpec& spec, const SliceOptions& opt);
  /// Advance one control tick; false once the slice is over (result() is then final).
  bool rt_tick() noexcept;
  [[nodiscard]] const SliceResult& result() const noexcept { return res_; }
  [[nodiscard]] const Plant& plant() const noexcept { return plant_; }

 private:
  void finish() noexcept;
  void record(const control::ControllerOutput& out, double t);

  const common::Config& cfg_;
  SliceSpec spec_;
  SliceOptions opt_;
  Plant plant_;
  double dt_, ctrl_dt_, accel_, x_center_, contact_n_;
  int decim_;
  Eigen::Matrix3d rot_;
  common::Vec3 tare_ = common::Vec3::Zero();
  common::TimeNs t0_ = 0;
  ft::Butterworth2 filt_x_, filt_z_;
  control::CuttingController ctrl_;
  control::SetPoints sp_;
  SliceResult res_;
  double fx_ = 0, fz_ = 0;
  common::Vec3 last_pos_ = common::Vec3::Zero();
  double contact_z_;
  double done_at_ = -1;
  bool over_ = false;
};

class Lockstep {
 public:
  Lockstep(const FoodLibrary& foods, const KnifeLibrary& knives, const common::Config& cfg,
           PlantConfig plant_cfg = {});
  SliceResult run_slice(const SliceSpec& spec, const SliceOptions& opt = {});
  [[nodiscard]] const common::Config& config() const { return cfg_; }

 private:
  const FoodLibrary& foods_;
  const KnifeLibrary& knives_;
  common::Config cfg_;
  PlantConfig plant_cfg_;
};

}  // namespace robocut::sim
