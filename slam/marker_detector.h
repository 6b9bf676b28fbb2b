// The marker front end: ArUco detection with sub-pixel corners and each marker's pose
// from its four corners by IPPE (Collins & Bartoli 2014), keeping both solutions with
// their reprojection errors, as UcoSLAM does. A single view's pose is trusted alone only
// when the second solution is clearly worse (error ratio >= min_ratio, UcoSLAM's 3);
// otherwise later views resolve it.
//
// Corner refinement, in two steps. First cornerSubPix with a half-window adapted to the
// marker's cell size (about 0.4 cells, 2-5 px): OpenCV's fixed 5 px window reaches the
// inner bits' corners on small markers (measured on rendered frames, 1-2 px errors at
// 20 px a side). cornerSubPix still puts the corners 0.4 px inside the true ones on
// rendered frames (tests/slam_frontend_test.cpp): the camera's tone curve brightens a
// blurred edge, and on a blurred convex corner the gradients pull the estimate inwards.
// The markers then look 2 % smaller, so 2 % farther, and the map's metric scale is off
// by as much. So, second, each side of the black border is fitted as a straight line
// (in the undistorted image) through the points where the intensity, the tone curve
// undone, is halfway between the border's black and the margin's white; the corners are
// the sides' crossings (on rendered frames: 0.02 px outwards, the side within 0.3 %).
// The tone curve is the camera's: `gamma` 2.2, the common display encoding, or 1 for a
// linear camera. Where a side cannot be fitted, cornerSubPix's corners stay. Off by
// default for now (MarkerDetectorOptions::edge_refinement).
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
  // Corners as the crossings of the black border's four sides, each fitted to where the
  // intensity, the camera's tone curve undone, is halfway between black and white.
  // Experimental, off by default (`mhslam run --marker-edges`): the corners are right,
  // but at full length (three seeds) the baseline lost seq02's scale in two seeds of
  // three (4.3 and 8.4 m against 0.13 and 1.74 m): after a stretch tracked on one marker,
  // the mapped markers' corners are outliers to the drifting map and are not used
  // (README, "Marker corners").
  bool edge_refinement = false;
  double gamma = 2.2;          // the camera's tone curve exponent (8-bit value = linear^(1/gamma))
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
