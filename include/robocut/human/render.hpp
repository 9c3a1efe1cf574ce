// A rendered human rig: a pinhole camera watching the knife plane, the knife with its AprilTag
// drawn in perspective with supersampling, blur and seeded noise. The tests' ground truth and
// the shipped example (robocut-human render-example) come from it.
#pragma once

#include <random>
#include <string>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "robocut/human/calibration.hpp"

namespace robocut::human {

struct RenderCamera {
  int width = 640, height = 480;
  double fx = 900, fy = 900, cx = 320, cy = 240;
  double distance_m = 0.45;          ///< along the optical axis to the knife plane
  double tilt_deg = 0, yaw_deg = 0;  ///< about the camera's x and y axes
  double x0_m = 0, z0_m = 0.06;      ///< the plane point on the optical axis
  [[nodiscard]] Intrinsics intrinsics() const { return {fx, fy, cx, cy}; }
};

struct RenderTag {
  std::string family = "tag36h11";
  int id = 3;
  double size_m = 0.03;             ///< edge of the black square
  double dx_m = 0.0, dz_m = 0.055;  ///< tag centre relative to the knife tip, in the plane
};

class RigRenderer {
 public:
  RigRenderer(const RenderCamera& cam, const RenderTag& tag);
  /// Pixel of a plane point (x, z) [m].
  [[nodiscard]] Eigen::Vector2d project(double x, double z) const;
  /// Where the tag centre appears with the tip at (x, z).
  [[nodiscard]] Eigen::Vector2d tag_centre_px(double x, double z) const;
  /// A frame with the tip at (x, z): board, blade, tag; Gaussian blur, then noise.
  cv::Mat render(double x, double z, double blur_px, double noise, std::mt19937& rng) const;

 private:
  [[nodiscard]] int shade(double x, double z, double tip_x, double tip_z) const;
  /// Board and wall behind the knife: a soft grain.
  static int board(double x, double z);
  RenderCamera cam_;
  RenderTag tag_;
  Eigen::Matrix3d g_;      // plane (x, z, 1) -> image
  Eigen::Matrix3d g_inv_;  // image -> plane
  int total_ = 0, border_ = 0;
  std::vector<unsigned char> cells_;
  cv::Mat background_;  // CV_32F, the board alone
};

}  // namespace robocut::human
