#include "slam/frontend.h"

#include <chrono>
#include <cstring>

#include <opencv2/calib3d.hpp>

#include "core/error.h"

namespace mhslam::slam {
namespace {

// Keypoints on a marker (its bits and its white margin) are dropped, as UcoSLAM does:
// the bit pattern repeats, so they mismatch easily, and the marker corners already
// carry that information.
void RemoveKeypointsOnMarkers(const std::vector<MarkerObservation>& markers, OrbFeatures* orb) {
  if (markers.empty()) return;
  std::vector<std::array<Eigen::Vector2d, 4>> quads;
  for (const auto& m : markers) {
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    for (const auto& p : m.corners_px) c += 0.25 * p;
    std::array<Eigen::Vector2d, 4> q;
    for (size_t k = 0; k < 4; ++k) q[k] = c + 1.6 * (m.corners_px[k] - c);  // the margin and a little more
    quads.push_back(q);
  }
  auto inside = [](const std::array<Eigen::Vector2d, 4>& q, const Eigen::Vector2d& p) {
    int sign = 0;
    for (size_t k = 0; k < 4; ++k) {
      const Eigen::Vector2d a = q[k], b = q[(k + 1) % 4];
      const double cross = (b - a).x() * (p - a).y() - (b - a).y() * (p - a).x();
      const int s = cross > 0 ? 1 : -1;
      if (sign == 0) sign = s;
      if (s != sign) return false;
    }
    return true;
  };
  size_t out = 0;
  for (size_t i = 0; i < orb->keypoints.size(); ++i) {
    const Eigen::Vector2d p(orb->keypoints[i].pt.x, orb->keypoints[i].pt.y);
    bool drop = false;
    for (const auto& q : quads) drop = drop || inside(q, p);
    if (drop) continue;
    if (out != i) {
      orb->keypoints[out] = orb->keypoints[i];
      orb->descriptors.row(static_cast<int>(i)).copyTo(orb->descriptors.row(static_cast<int>(out)));
    }
    ++out;
  }
  orb->keypoints.resize(out);
  orb->descriptors = orb->descriptors.rowRange(0, static_cast<int>(out));
}

}  // namespace

Frontend::Frontend(const CameraCalibration& calibration, const OrbOptions& orb, const MarkerDetectorOptions& markers,
                   bool detect_markers)
    : calibration_(calibration), orb_(orb), markers_(markers, calibration), undistort_(calibration),
      detect_markers_(detect_markers) {
}

FrameFeatures Frontend::Process(const cv::Mat& grey, FrontendTimes* times) const {
  if (grey.cols != calibration_.image_width || grey.rows != calibration_.image_height) {
    throw InputError("frame is " + std::to_string(grey.cols) + "x" + std::to_string(grey.rows) +
                     " pixels but the calibration is for " + std::to_string(calibration_.image_width) + "x" +
                     std::to_string(calibration_.image_height));
  }
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  OrbFeatures orb = orb_.Extract(grey);
  const auto t1 = Clock::now();
  FrameFeatures f;
  if (detect_markers_) f.markers = markers_.Detect(grey);
  const auto t2 = Clock::now();
  RemoveKeypointsOnMarkers(f.markers, &orb);
  const size_t n = orb.keypoints.size();
  f.points.resize(n);
  f.octave.resize(n);
  f.angle.resize(n);
  f.descriptors.resize(n);
  if (calibration_.HasDistortion() && n > 0) {
    std::vector<cv::Point2f> in(n), out;
    for (size_t i = 0; i < n; ++i) in[i] = orb.keypoints[i].pt;
    undistort_.Apply(in, &out);
    for (size_t i = 0; i < n; ++i) f.points[i] = Eigen::Vector2d(out[i].x, out[i].y);
  } else {
    for (size_t i = 0; i < n; ++i) f.points[i] = Eigen::Vector2d(orb.keypoints[i].pt.x, orb.keypoints[i].pt.y);
  }
  for (size_t i = 0; i < n; ++i) {
    f.octave[i] = orb.keypoints[i].octave;
    f.angle[i] = orb.keypoints[i].angle;
    std::memcpy(f.descriptors[i].data(), orb.descriptors.ptr<uint8_t>(static_cast<int>(i)), 32);
  }
  if (times) {
    times->orb_s = std::chrono::duration<double>(t1 - t0).count();
    times->markers_s = std::chrono::duration<double>(t2 - t1).count();
  }
  return f;
}

}  // namespace mhslam::slam
