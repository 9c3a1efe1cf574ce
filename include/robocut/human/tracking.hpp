// The human rig's camera side: frames from a video file or a folder of images, the AprilTag on
// the knife found in each (libapriltag), and the knife-tip trajectory (docs/human-evaluation.md).
//
// Not real-time code: runs offline in robocut-human, never on a daemon thread.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace robocut::human {

class PlaneCalibration;

/// One grey-scale frame and its time since the first frame.
struct Frame {
  int index = 0;
  double t_s = 0;
  cv::Mat gray;      ///< CV_8UC1
  std::string name;  ///< file name (folder) or "frame N" (video)
};

/// Frames in order. Open with open_frames(); tests feed rendered frames through their own.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  /// The next frame; false at the end. Throws IoError for a frame that cannot be decoded.
  virtual bool next(Frame& out) = 0;
  [[nodiscard]] virtual double fps() const = 0;
  /// Frames in the source, -1 when the container does not say.
  [[nodiscard]] virtual int count() const = 0;
  [[nodiscard]] virtual std::string describe() const = 0;
};

/// A video file (any container OpenCV's videoio reads: AVI/MJPEG built in, others through
/// FFmpeg) or a folder of images (png, jpg, pgm, bmp, tif; in name order). Frame i is at
/// i / fps: the container's rate for a video unless `fps` > 0 overrides it; a folder needs `fps`.
/// Throws IoError (cannot open or no frames) or UsageError (a folder without fps).
std::unique_ptr<FrameSource> open_frames(const std::string& path, double fps = 0);

struct TagDetectorOptions {
  std::string family = "tag36h11";  ///< tag36h11, tag25h9, tag16h5, tagStandard41h12
  int tag_id = -1;                  ///< the knife's tag; -1: the best-decoded tag of any id
  double decimate = 1.0;            ///< libapriltag quad_decimate (1: full resolution)
  double blur_sigma = 0.0;          ///< libapriltag quad_sigma
  int max_hamming = 1;              ///< bits corrected (more: more false positives)
  double min_margin = 15.0;         ///< decision margin below which a detection is refused
  int threads = 1;
};

/// One tag in one frame: centre (the projected tag centre, sub-pixel) and corners in pixels.
struct Detection {
  int id = -1;
  double u = 0, v = 0;
  double corners[4][2] = {};
  double margin = 0;
  int hamming = 0;
};

/// libapriltag behind RAII. Not thread-safe (one per thread).
class TagDetector {
 public:
  /// Throws UsageError for an unknown family or bad option, naming it and the known ones.
  explicit TagDetector(const TagDetectorOptions& opt);
  ~TagDetector();
  TagDetector(const TagDetector&) = delete;
  TagDetector& operator=(const TagDetector&) = delete;
  /// The knife's tag in a CV_8UC1 frame, or nothing.
  std::optional<Detection> detect(const cv::Mat& gray);
  [[nodiscard]] const TagDetectorOptions& options() const { return opt_; }

 private:
  TagDetectorOptions opt_;
  void* td_ = nullptr;   // apriltag_detector_t
  void* fam_ = nullptr;  // apriltag_family_t
  void (*destroy_)(void*) = nullptr;
};

/// The families TagDetector knows.
std::vector<std::string> tag_families();

struct TrackPoint {
  int frame = 0;
  double t_s = 0;
  bool detected = false;
  Detection det;
  double x_m = 0, z_m = 0;  ///< the knife tip in the robot's base frame (with a calibration)
};

/// The tracked video. Frames without a detection stay in `points` with detected = false.
struct Track {
  std::string source;
  double fps = 0;
  int width = 0, height = 0;
  bool calibrated = false;
  std::vector<TrackPoint> points;
  [[nodiscard]] int detected() const;
  /// [first, last] frame index runs without a detection.
  [[nodiscard]] std::vector<std::pair<int, int>> missing_runs() const;
};

/// Detect the tag in every frame; with `calib`, map each centre to the tip position.
/// `progress(done, total)` is called every 50 frames (total -1 when unknown).
Track track_frames(FrameSource& src, TagDetector& det, const PlaneCalibration* calib = nullptr,
                   const std::function<void(int, int)>& progress = {});

/// The track as CSV: frame,t_s,detected,u_px,v_px,margin,x_m,z_m (x, z empty uncalibrated).
std::string track_csv(const Track& t);

/// `frame` with the detection drawn (quad, centre, id) and the tip path so far: a picture for
/// the docs and for checking a session by eye. BGR, enlarged `scale` times.
cv::Mat annotate(const cv::Mat& gray, const Track& t, int frame, double scale = 1.0);

}  // namespace robocut::human
