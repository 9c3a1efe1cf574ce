// Image-to-plane calibration of the human rig: the robot holds the tagged knife and moves it
// known distances along x and z; the tag centres seen while it dwells and the TCP positions its
// session log gives are paired and a plane homography (with the paper's per-axis scale beside
// it) is fitted with Ceres under a robust loss (docs/human-evaluation.md).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "robocut/human/tracking.hpp"

namespace robocut::human {

/// Pinhole intrinsics [px], optional: with them the fit also reports the camera's tilt and its
/// distance to the knife plane.
struct Intrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
};

/// One still position: the tag centre in the image and the tip in the base frame.
struct PlanePoint {
  double u = 0, v = 0;  ///< px
  double x = 0, z = 0;  ///< m
};

/// A run of samples that stayed still: mean of its middle (the settling ends are dropped).
struct Dwell {
  double t0_s = 0, t1_s = 0;
  double a = 0, b = 0;
  int samples = 0;
};

/// Still runs in a sampled 2-D path: speed below `max_speed` (units of a,b per second) for at
/// least `min_s`, the speed taken over `window_s`. `valid` (optional) marks usable samples; an
/// invalid one ends a run.
std::vector<Dwell> find_dwells(const std::vector<double>& t, const std::vector<double>& a,
                               const std::vector<double>& b, double max_speed, double min_s,
                               const std::vector<bool>& valid = {}, double window_s = 0.1);

struct CalibrationOptions {
  std::optional<Intrinsics> camera;
  double huber_mm = 1.0;           ///< robust loss scale
  double min_span_mm = 10.0;       ///< the motion needed along x and along z
  double robot_still_mm_s = 2.0;   ///< TCP speed below which the robot dwells
  double video_still_px_s = 12.0;  ///< tag speed below which the image dwells
  double min_dwell_s = 0.4;
  std::string model = "homography";  ///< what to_plane() uses: "homography" or "scale"
};

class PlaneCalibration {
 public:
  Eigen::Matrix3d h = Eigen::Matrix3d::Identity();  ///< image [px] -> plane (x, z) [m]
  /// The paper's model: x = x0 + sx u, z = z0 + sz v (exact only without tilt).
  double x0_m = 0, sx_m_per_px = 0, z0_m = 0, sz_m_per_px = 0;
  std::string model = "homography";
  int points = 0;
  double rms_mm = 0, max_mm = 0;                          ///< residuals of the homography
  double scale_rms_mm = 0;                                ///< residuals of the per-axis scale model
  double centre_mm_per_px_x = 0, centre_mm_per_px_z = 0;  ///< homography at the points' centre
  std::optional<Intrinsics> camera;
  /// With intrinsics: the angle between the optical axis and the knife plane's normal, and the
  /// perpendicular distance from the camera centre to the plane.
  std::optional<double> tilt_deg, distance_m;
  std::vector<PlanePoint> pairs;
  std::vector<double> residual_mm;  ///< per pair

  /// The tip position for a tag centre, by the chosen model.
  [[nodiscard]] Eigen::Vector2d to_plane(double u, double v) const;
};

/// Fit from four or more pairs that span `min_span_mm` along x and z. Throws UsageError for an
/// unknown model, InsufficientDataError naming what is missing (too few points, no motion,
/// collinear points).
PlaneCalibration fit_calibration(const std::vector<PlanePoint>& pts, const CalibrationOptions& o);

/// Pair the dwells of a tracked calibration video with the robot's (TCP x, z from its session
/// log, in order) and fit. Throws InsufficientDataError: no tag seen, the robot did not move, the
/// two disagree on the number or the timing of the dwells (each named with counts and times).
PlaneCalibration calibrate(const Track& video, const std::string& robot_log,
                           const CalibrationOptions& o);

/// Versioned file "robocut-human-calib/1" (JSON), written atomically.
void save_calibration(const std::string& path, const PlaneCalibration& c,
                      const Track* video = nullptr);
/// Throws IoError / FormatError naming the path and the key.
PlaneCalibration load_calibration(const std::string& path);

}  // namespace robocut::human
