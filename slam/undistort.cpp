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

void PixelUndistorter::Distort(const std::vector<cv::Point2f>& in, std::vector<cv::Point2f>* out) const {
  if (identity_ || in.empty()) {
    *out = in;
    return;
  }
  const double fx = K_.at<double>(0, 0), fy = K_.at<double>(1, 1), cx = K_.at<double>(0, 2), cy = K_.at<double>(1, 2);
  if (fisheye_) {
    std::vector<cv::Point2f> normalised;
    for (const cv::Point2f& p : in) {
      normalised.emplace_back(static_cast<float>((p.x - cx) / fx), static_cast<float>((p.y - cy) / fy));
    }
    cv::fisheye::distortPoints(normalised, *out, K_, D_);
    return;
  }
  std::vector<cv::Point3f> rays;
  for (const cv::Point2f& p : in) {
    rays.emplace_back(static_cast<float>((p.x - cx) / fx), static_cast<float>((p.y - cy) / fy), 1.0f);
  }
  cv::projectPoints(rays, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K_, D_, *out);
}

}  // namespace mhslam::slam
