// Pixel undistortion through the calibration's model (radial-tangential or
// equidistant): the SLAM undistorts points, never whole images.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "core/calibration.h"

namespace mhslam::slam {

class PixelUndistorter {
 public:
  explicit PixelUndistorter(const CameraCalibration& calibration);
  // Distorted pixels in, undistorted pixels (same K) out; a copy without distortion.
  void Apply(const std::vector<cv::Point2f>& in, std::vector<cv::Point2f>* out) const;
  // The inverse: undistorted pixels in, distorted pixels out.
  void Distort(const std::vector<cv::Point2f>& in, std::vector<cv::Point2f>* out) const;

 private:
  bool identity_ = true, fisheye_ = false;
  cv::Mat K_, D_;
};

}  // namespace mhslam::slam
