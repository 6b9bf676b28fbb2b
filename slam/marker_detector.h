// The marker front end: ArUco detection with sub-pixel corners and each marker's pose
// from its four corners by IPPE (Collins & Bartoli 2014), keeping both solutions with
// their reprojection errors, as UcoSLAM does. A single view's pose is trusted alone only
// when the second solution is clearly worse (error ratio >= min_ratio, UcoSLAM's 3);
// otherwise later views resolve it.
//
// Corner refinement: cornerSubPix with a half-window adapted to the marker's cell size
// (about 0.4 cells, 2-5 px). OpenCV's fixed 5 px window reaches the inner bits' corners
// on small markers: measured on rendered frames, 1-2 px errors at 20 px a side.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/calibration.h"
#include "core/pose.h"

namespace mhslam::slam {

struct MarkerDetectorOptions {
  std::string dictionary = "DICT_APRILTAG_36h11";
  double marker_size = 0.17;   // metres, side of the black square
  double min_ratio = 3.0;      // IPPE error ratio above which one view's pose is trusted
  double min_side_px = 12.0;   // smaller detections are dropped (too few pixels a cell)
  void Check() const;          // throws InputError
};

struct MarkerObservation {
  int id = -1;
  std::array<Eigen::Vector2d, 4> corners_px;  // refined, in the (distorted) image; ArUco order
  std::array<Eigen::Vector2d, 4> corners_undistorted;  // pixels, distortion removed (same K)
  std::array<Pose3, 2> T_c_m;                 // IPPE solutions, best first
  std::array<double, 2> error_px{0.0, 0.0};   // their RMS reprojection errors, pixels
  double side_px = 0.0;                       // mean side length, pixels
  double Ratio() const { return error_px[1] / std::max(error_px[0], 1e-9); }
};

class MarkerDetector {
 public:
  MarkerDetector(const MarkerDetectorOptions& options, const CameraCalibration& calibration);
  ~MarkerDetector();
  MarkerDetector(const MarkerDetector&) = delete;
  MarkerDetector& operator=(const MarkerDetector&) = delete;

  // `grey` is CV_8UC1 of the calibration's size.
  std::vector<MarkerObservation> Detect(const cv::Mat& grey) const;
  bool Unambiguous(const MarkerObservation& m) const { return m.Ratio() >= options_.min_ratio; }

 private:
  struct Impl;
  MarkerDetectorOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mhslam::slam
