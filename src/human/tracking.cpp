#include "robocut/human/tracking.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagStandard41h12.h>
}

#include "robocut/common/error.hpp"
#include "robocut/human/calibration.hpp"

namespace robocut::human {
namespace {

struct FamilyEntry {
  const char* name;
  apriltag_family_t* (*create)();
  void (*destroy)(apriltag_family_t*);
};
const FamilyEntry kFamilies[] = {
    {"tag36h11", tag36h11_create, tag36h11_destroy},
    {"tag25h9", tag25h9_create, tag25h9_destroy},
    {"tag16h5", tag16h5_create, tag16h5_destroy},
    {"tagStandard41h12", tagStandard41h12_create, tagStandard41h12_destroy},
};

std::string family_list() {
  std::string s;
  for (const auto& f : kFamilies) s += (s.empty() ? "" : ", ") + std::string(f.name);
  return s;
}

cv::Mat to_gray(const cv::Mat& m) {
  if (m.channels() == 1 && m.depth() == CV_8U) return m;
  cv::Mat g;
  if (m.channels() == 3) {
    cv::cvtColor(m, g, cv::COLOR_BGR2GRAY);
  } else if (m.channels() == 4) {
    cv::cvtColor(m, g, cv::COLOR_BGRA2GRAY);
  } else {
    g = m;
  }
  if (g.depth() != CV_8U) g.convertTo(g, CV_8U, g.depth() == CV_16U ? 1.0 / 256 : 1.0);
  return g;
}

class VideoSource final : public FrameSource {
 public:
  VideoSource(const std::string& path, double fps) : path_(path) {
    // FFmpeg reads nearly every container and codec; OpenCV's own MJPEG reader is the fallback
    // for AVI/MJPEG. Not CAP_ANY: probing GStreamer and camera backends on a bad file prints
    // pages of warnings and leaks inside those libraries.
    bool opened = false;
    for (const int api :
         {static_cast<int>(cv::CAP_FFMPEG), static_cast<int>(cv::CAP_OPENCV_MJPEG)}) {
      if (cap_.open(path, api) && cap_.isOpened()) {
        opened = true;
        break;
      }
    }
    if (!opened)
      throw IoError("cannot open the video " + path +
                    ": OpenCV could not read it (not a video, or a codec it lacks; a folder of "
                    "frames works too)");
    fps_ = fps > 0 ? fps : cap_.get(cv::CAP_PROP_FPS);
    if (!(fps_ > 0))
      throw UsageError("the video " + path + " does not say its frame rate: give --fps");
    count_ = static_cast<int>(cap_.get(cv::CAP_PROP_FRAME_COUNT));
    if (count_ <= 0) count_ = -1;
  }
  bool next(Frame& out) override {
    cv::Mat m;
    if (!cap_.read(m) || m.empty()) {
      if (index_ == 0) throw IoError("the video " + path_ + " has no frames OpenCV can decode");
      return false;
    }
    out.index = index_;
    out.t_s = index_ / fps_;
    out.gray = to_gray(m).clone();
    out.name = "frame " + std::to_string(index_);
    ++index_;
    return true;
  }
  [[nodiscard]] double fps() const override { return fps_; }
  [[nodiscard]] int count() const override { return count_; }
  [[nodiscard]] std::string describe() const override { return path_; }

 private:
  std::string path_;
  cv::VideoCapture cap_;
  double fps_ = 0;
  int count_ = -1, index_ = 0;
};

class FolderSource final : public FrameSource {
 public:
  FolderSource(const std::string& dir, double fps) : dir_(dir), fps_(fps) {
    if (!(fps > 0))
      throw UsageError("a folder of frames (" + dir + ") needs its frame rate: give --fps");
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
      if (!e.is_regular_file()) continue;
      std::string ext = e.path().extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
      if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".pgm" || ext == ".bmp" ||
          ext == ".tif" || ext == ".tiff")
        files_.push_back(e.path().string());
    }
    std::sort(files_.begin(), files_.end());
    if (files_.empty())
      throw IoError("the folder " + dir + " holds no frames (png, jpg, pgm, bmp, tif)");
  }
  bool next(Frame& out) override {
    if (index_ >= files_.size()) return false;
    const std::string& f = files_[index_];
    cv::Mat m = cv::imread(f, cv::IMREAD_GRAYSCALE);
    if (m.empty()) throw IoError("cannot decode the frame " + f);
    out.index = static_cast<int>(index_);
    out.t_s = static_cast<double>(index_) / fps_;
    out.gray = m;
    out.name = std::filesystem::path(f).filename().string();
    ++index_;
    return true;
  }
  [[nodiscard]] double fps() const override { return fps_; }
  [[nodiscard]] int count() const override { return static_cast<int>(files_.size()); }
  [[nodiscard]] std::string describe() const override { return dir_; }

 private:
  std::string dir_;
  double fps_;
  std::vector<std::string> files_;
  std::size_t index_ = 0;
};

}  // namespace

std::unique_ptr<FrameSource> open_frames(const std::string& path, double fps) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return std::make_unique<FolderSource>(path, fps);
  if (!std::filesystem::exists(path, ec)) throw IoError("no such video or folder: " + path);
  return std::make_unique<VideoSource>(path, fps);
}

std::vector<std::string> tag_families() {
  std::vector<std::string> v;
  for (const auto& f : kFamilies) v.emplace_back(f.name);
  return v;
}

TagDetector::TagDetector(const TagDetectorOptions& opt) : opt_(opt) {
  const FamilyEntry* fe = nullptr;
  for (const auto& f : kFamilies)
    if (opt.family == f.name) fe = &f;
  if (!fe)
    throw UsageError("unknown tag family '" + opt.family + "' (known: " + family_list() + ")");
  if (opt.max_hamming < 0 || opt.max_hamming > 3)
    throw UsageError("tag max_hamming must be 0..3, not " + std::to_string(opt.max_hamming));
  if (!(opt.decimate >= 1.0))
    throw UsageError("tag decimate must be >= 1, not " + std::to_string(opt.decimate));
  auto* fam = fe->create();
  if (opt.tag_id >= static_cast<int>(fam->ncodes)) {
    const auto n = fam->ncodes;
    fe->destroy(fam);
    throw UsageError("tag id " + std::to_string(opt.tag_id) + " does not exist in " + opt.family +
                     " (ids 0.." + std::to_string(n - 1) + ")");
  }
  auto* td = apriltag_detector_create();
  apriltag_detector_add_family_bits(td, fam, opt.max_hamming);
  td->quad_decimate = static_cast<float>(opt.decimate);
  td->quad_sigma = static_cast<float>(opt.blur_sigma);
  td->nthreads = std::max(1, opt.threads);
  td->refine_edges = true;
  td_ = td;
  fam_ = fam;
  destroy_ = reinterpret_cast<void (*)(void*)>(fe->destroy);
}

TagDetector::~TagDetector() {
  auto* td = static_cast<apriltag_detector_t*>(td_);
  if (td) apriltag_detector_destroy(td);
  if (fam_ && destroy_) destroy_(fam_);
}

std::optional<Detection> TagDetector::detect(const cv::Mat& gray_in) {
  const cv::Mat gray = to_gray(gray_in);
  cv::Mat cont = gray.isContinuous() ? gray : gray.clone();
  image_u8_t im{cont.cols, cont.rows, static_cast<int32_t>(cont.step[0]), cont.data};
  auto* dets = apriltag_detector_detect(static_cast<apriltag_detector_t*>(td_), &im);
  std::optional<Detection> best;
  for (int i = 0; i < zarray_size(dets); ++i) {
    apriltag_detection_t* d = nullptr;
    zarray_get(dets, i, &d);
    if (opt_.tag_id >= 0 && d->id != opt_.tag_id) continue;
    if (d->decision_margin < opt_.min_margin) continue;
    if (best && best->margin >= d->decision_margin) continue;
    Detection x;
    x.id = d->id;
    x.u = d->c[0];
    x.v = d->c[1];
    for (int k = 0; k < 4; ++k) {
      x.corners[k][0] = d->p[k][0];
      x.corners[k][1] = d->p[k][1];
    }
    x.margin = d->decision_margin;
    x.hamming = d->hamming;
    best = x;
  }
  apriltag_detections_destroy(dets);
  return best;
}

int Track::detected() const {
  return static_cast<int>(
      std::count_if(points.begin(), points.end(), [](const TrackPoint& p) { return p.detected; }));
}

std::vector<std::pair<int, int>> Track::missing_runs() const {
  std::vector<std::pair<int, int>> runs;
  for (const auto& p : points) {
    if (p.detected) continue;
    if (!runs.empty() && runs.back().second == p.frame - 1) {
      runs.back().second = p.frame;
    } else {
      runs.emplace_back(p.frame, p.frame);
    }
  }
  return runs;
}

Track track_frames(FrameSource& src, TagDetector& det, const PlaneCalibration* calib,
                   const std::function<void(int, int)>& progress) {
  Track t;
  t.source = src.describe();
  t.fps = src.fps();
  t.calibrated = calib != nullptr;
  Frame f;
  while (src.next(f)) {
    t.width = f.gray.cols;
    t.height = f.gray.rows;
    TrackPoint p;
    p.frame = f.index;
    p.t_s = f.t_s;
    if (auto d = det.detect(f.gray)) {
      p.detected = true;
      p.det = *d;
      if (calib) {
        const Eigen::Vector2d xz = calib->to_plane(d->u, d->v);
        p.x_m = xz.x();
        p.z_m = xz.y();
      }
    }
    t.points.push_back(p);
    if (progress && t.points.size() % 50 == 0)
      progress(static_cast<int>(t.points.size()), src.count());
  }
  if (progress) progress(static_cast<int>(t.points.size()), src.count());
  return t;
}

std::string track_csv(const Track& t) {
  std::ostringstream o;
  o.precision(9);
  o << "frame,t_s,detected,u_px,v_px,margin,x_m,z_m\n";
  for (const auto& p : t.points) {
    o << p.frame << ',' << p.t_s << ',' << (p.detected ? 1 : 0) << ',';
    if (p.detected) {
      o << p.det.u << ',' << p.det.v << ',' << p.det.margin << ',';
      if (t.calibrated) {
        o << p.x_m << ',' << p.z_m;
      } else {
        o << ',';
      }
    } else {
      o << ",,,,";
    }
    o << '\n';
  }
  return o.str();
}

cv::Mat annotate(const cv::Mat& gray, const Track& t, int frame, double scale) {
  if (!(scale > 0 && scale <= 8)) throw UsageError("annotate scale must be in (0, 8]");
  cv::Mat big;
  cv::resize(to_gray(gray), big, cv::Size(), scale, scale, cv::INTER_LINEAR);
  cv::Mat bgr;
  cv::cvtColor(big, bgr, cv::COLOR_GRAY2BGR);
  const auto px = [scale](double u, double v) { return cv::Point2d(u * scale, v * scale); };
  const cv::Scalar path_colour(0, 200, 255), quad_colour(0, 255, 0), centre_colour(0, 0, 255);
  cv::Point prev(-1, -1);
  for (const auto& p : t.points) {
    if (p.frame > frame) break;
    if (!p.detected) {
      prev = {-1, -1};
      continue;
    }
    const cv::Point c(static_cast<int>(std::lround(p.det.u * scale)),
                      static_cast<int>(std::lround(p.det.v * scale)));
    if (prev.x >= 0) cv::line(bgr, prev, c, path_colour, 1, cv::LINE_AA);
    prev = c;
    if (p.frame != frame) continue;
    for (int k = 0; k < 4; ++k) {
      const auto& a = p.det.corners[k];
      const auto& b = p.det.corners[(k + 1) % 4];
      cv::line(bgr, px(a[0], a[1]), px(b[0], b[1]), quad_colour, 1, cv::LINE_AA);
    }
    cv::circle(bgr, c, 3, centre_colour, -1, cv::LINE_AA);
    char text[96];
    if (t.calibrated) {
      std::snprintf(text, sizeof text, "id %d  x %.1f mm  z %.1f mm", p.det.id, p.x_m * 1e3,
                    p.z_m * 1e3);
    } else {
      std::snprintf(text, sizeof text, "id %d  (%.1f, %.1f) px", p.det.id, p.det.u, p.det.v);
    }
    cv::putText(bgr, text, cv::Point(8, 18), cv::FONT_HERSHEY_SIMPLEX, 0.5,
                cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  return bgr;
}

}  // namespace robocut::human
