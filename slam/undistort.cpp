#include "slam/undistort.h"

#include <opencv2/calib3d.hpp>

namespace mhslam::slam {

PixelUndistorter::PixelUndistorter(const CameraCalibration& c)
    : identity_(!c.HasDistortion()), fisheye_(c.distortion_model == DistortionModel::kEquidistant) {
  K_ = (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
  D_ = cv::Mat(1, fisheye_ ? 4 : 5, CV_64F);
  for (int i = 0; i < D_.cols; ++i) D_.at<double>(0, i) = c.distortion[static_cast<size_t>(i)];
}

void PixelUndistorter::Apply(const std::vector<cv::Point2f>& in, std::vector<cv::Point2f>* out) const {
  if (identity_ || in.empty()) {
    *out = in;
  } else if (fisheye_) {
    cv::fisheye::undistortPoints(in, *out, K_, D_, cv::noArray(), K_);
  } else {
    cv::undistortPoints(in, *out, K_, D_, cv::noArray(), K_);
  }
}

}  // namespace mhslam::slam
