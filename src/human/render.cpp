#include "robocut/human/render.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagStandard41h12.h>
}

#include "robocut/common/error.hpp"

namespace robocut::human {
namespace {

constexpr double kBladeHalfLength = 0.10;  // m either side of the tip along x
constexpr double kBladeHeight = 0.085;     // m above the edge

}  // namespace

RigRenderer::RigRenderer(const RenderCamera& cam, const RenderTag& tag) : cam_(cam), tag_(tag) {
  apriltag_family_t* fam = nullptr;
  void (*destroy)(apriltag_family_t*) = nullptr;
  if (tag.family == "tag36h11") {
    fam = tag36h11_create();
    destroy = tag36h11_destroy;
  } else if (tag.family == "tag25h9") {
    fam = tag25h9_create();
    destroy = tag25h9_destroy;
  } else if (tag.family == "tag16h5") {
    fam = tag16h5_create();
    destroy = tag16h5_destroy;
  } else if (tag.family == "tagStandard41h12") {
    fam = tagStandard41h12_create();
    destroy = tagStandard41h12_destroy;
  } else {
    throw UsageError("cannot render tag family '" + tag.family + "'");
  }
  if (tag.id < 0 || tag.id >= static_cast<int>(fam->ncodes)) {
    destroy(fam);
    throw UsageError("tag id " + std::to_string(tag.id) + " is not in " + tag.family);
  }
  // The tag's cells as the family lays them out: black, a white ring at the white border, the
  // code's bits (1 = white) inside the black border.
  total_ = fam->total_width;
  border_ = fam->width_at_border;
  cells_.assign(static_cast<std::size_t>(total_ * total_), 0);
  const int white_w = fam->width_at_border + (fam->reversed_border ? 0 : 2);
  const int white_s = (total_ - white_w) / 2;
  for (int i = 0; i < white_w; ++i) {
    const int lo = white_s, hi = white_s + white_w - 1;
    cells_[static_cast<std::size_t>(lo * total_ + white_s + i)] = 1;
    cells_[static_cast<std::size_t>(hi * total_ + white_s + i)] = 1;
    cells_[static_cast<std::size_t>((white_s + i) * total_ + lo)] = 1;
    cells_[static_cast<std::size_t>((white_s + i) * total_ + hi)] = 1;
  }
  const int bs = (total_ - fam->width_at_border) / 2;
  const std::uint64_t code = fam->codes[tag.id];
  for (std::uint32_t i = 0; i < fam->nbits; ++i) {
    if ((code >> (fam->nbits - 1 - i)) & 1U)
      cells_[static_cast<std::size_t>((static_cast<int>(fam->bit_y[i]) + bs) * total_ +
                                      static_cast<int>(fam->bit_x[i]) + bs)] = 1;
  }
  destroy(fam);

  const double deg = M_PI / 180.0;
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(cam.yaw_deg * deg, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(cam.tilt_deg * deg, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  Eigen::Matrix3d k;
  k << cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1;
  Eigen::Matrix3d rt;
  rt.col(0) = r.col(0);
  rt.col(1) = r.col(1);
  rt.col(2) = Eigen::Vector3d(0, 0, cam.distance_m);
  Eigen::Matrix3d plane;  // (x, z, 1) -> (a, b, 1): b grows downwards
  plane << 1, 0, -cam.x0_m, 0, -1, cam.z0_m, 0, 0, 1;
  g_ = k * rt * plane;
  g_inv_ = g_.inverse();
  // The board behind does not move: one sample per pixel, once.
  background_.create(cam.height, cam.width, CV_32F);
  for (int v = 0; v < cam.height; ++v) {
    auto* row = background_.ptr<float>(v);
    for (int u = 0; u < cam.width; ++u) {
      const Eigen::Vector3d q = g_inv_ * Eigen::Vector3d(u, v, 1.0);
      row[u] = static_cast<float>(board(q.x() / q.z(), q.y() / q.z()));
    }
  }
}

int RigRenderer::board(double x, double z) {
  return 78 + static_cast<int>(12.0 * std::sin(x * 180.0 + 0.3 * std::sin(z * 90.0)));
}

Eigen::Vector2d RigRenderer::project(double x, double z) const {
  const Eigen::Vector3d p = g_ * Eigen::Vector3d(x, z, 1.0);
  return p.head<2>() / p.z();
}

Eigen::Vector2d RigRenderer::tag_centre_px(double x, double z) const {
  return project(x + tag_.dx_m, z + tag_.dz_m);
}

int RigRenderer::shade(double x, double z, double tx, double tz) const {
  const double cell = tag_.size_m / border_;
  const double half = 0.5 * total_ * cell;
  const double lx = x - (tx + tag_.dx_m), lz = z - (tz + tag_.dz_m);
  if (std::abs(lx) < half && std::abs(lz) < half) {
    const int col = std::clamp(static_cast<int>(std::floor((lx + half) / cell)), 0, total_ - 1);
    const int row = std::clamp(static_cast<int>(std::floor((half - lz) / cell)), 0, total_ - 1);
    return cells_[static_cast<std::size_t>(row * total_ + col)] ? 232 : 22;
  }
  if (std::abs(lx) < half + 0.8 * cell && std::abs(lz) < half + 0.8 * cell) return 232;  // label
  if (std::abs(x - tx) < kBladeHalfLength && z >= tz && z < tz + kBladeHeight) return 170;
  return board(x, z);
}

cv::Mat RigRenderer::render(double tx, double tz, double blur_px, double noise,
                            std::mt19937& rng) const {
  cv::Mat img = background_.clone();
  // The blade's box in the image: supersampled there, one sample elsewhere.
  double umin = 1e9, umax = -1e9, vmin = 1e9, vmax = -1e9;
  for (double dx : {-kBladeHalfLength, kBladeHalfLength}) {
    for (double dz : {0.0, kBladeHeight}) {
      const auto p = project(tx + dx, tz + dz);
      umin = std::min(umin, p.x());
      umax = std::max(umax, p.x());
      vmin = std::min(vmin, p.y());
      vmax = std::max(vmax, p.y());
    }
  }
  // Plain arithmetic in the per-sample path (an unoptimised sanitizer build runs Eigen's
  // expression templates 50 times slower).
  double hi[9];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) hi[3 * r + c] = g_inv_(r, c);
  const auto sample = [&](double u, double v) {
    const double w = hi[6] * u + hi[7] * v + hi[8];
    return shade((hi[0] * u + hi[1] * v + hi[2]) / w, (hi[3] * u + hi[4] * v + hi[5]) / w, tx, tz);
  };
  // In the blade's box, a pixel whose four corners agree is uniform; one on an edge is
  // supersampled 6 x 6 (pixel centres at integer coordinates).
  constexpr int kSub = 6;
  const int u0 = std::max(0, static_cast<int>(umin) - 2);
  const int u1 = std::min(cam_.width - 1, static_cast<int>(umax) + 2);
  const int v0 = std::max(0, static_cast<int>(vmin) - 2);
  const int v1 = std::min(cam_.height - 1, static_cast<int>(vmax) + 2);
  const int cw = std::max(0, u1 - u0 + 2);
  std::vector<int> corner(static_cast<std::size_t>(cw) * 2);
  auto corner_row = [&](int v, int* out) {
    for (int k = 0; k < cw; ++k) out[k] = sample(u0 + k - 0.5, v - 0.5);
  };
  if (cw > 0 && v1 >= v0) corner_row(v0, corner.data());
  for (int v = v0; cw > 0 && v <= v1; ++v) {  // rows outside it show the board only
    auto* row = img.ptr<float>(v);
    int* top = corner.data() + ((v - v0) % 2) * cw;
    int* bottom = corner.data() + ((v - v0 + 1) % 2) * cw;
    corner_row(v + 1, bottom);
    for (int u = u0; u <= u1; ++u) {
      const int k = u - u0;
      const int c = top[k];
      if (c == top[k + 1] && c == bottom[k] && c == bottom[k + 1] && (c == 22 || c >= 170)) {
        row[u] = static_cast<float>(c);  // inside the blade, label or a cell
        continue;
      }
      int sum = 0;
      for (int i = 0; i < kSub; ++i)
        for (int j = 0; j < kSub; ++j)
          sum += sample(u - 0.5 + (i + 0.5) / kSub, v - 0.5 + (j + 0.5) / kSub);
      row[u] = static_cast<float>(sum) / (kSub * kSub);
    }
  }
  if (blur_px > 0) cv::GaussianBlur(img, img, cv::Size(0, 0), blur_px);
  if (noise > 0) {
    // OpenCV's generator, seeded from the caller's: the same seed draws the same frames.
    cv::RNG cr(static_cast<std::uint64_t>(rng()) << 32 | rng());
    cv::Mat n(img.size(), CV_32F);
    cr.fill(n, cv::RNG::NORMAL, 0.0, noise);
    img += n;
  }
  cv::Mat out;
  img.convertTo(out, CV_8U);  // saturating
  return out;
}

}  // namespace robocut::human
