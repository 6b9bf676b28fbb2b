#include "slam/marker_detector.h"

#include "slam/undistort.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include <opencv2/aruco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "core/aruco_dictionary.h"
#include "core/error.h"

namespace mhslam::slam {

struct MarkerDetector::Impl {
  cv::Ptr<cv::aruco::Dictionary> dictionary;
  cv::Ptr<cv::aruco::DetectorParameters> params;
  explicit Impl(const CameraCalibration& k) : undistort(k) {}
  cv::Matx33d K;
  PixelUndistorter undistort;
  int cells = 8;
  std::vector<cv::Point3f> object;
};

void MarkerDetectorOptions::Check() const {
  if (!FindArucoDictionary(dictionary)) throw InputError("unknown ArUco dictionary '" + dictionary + "'");
  if (!(marker_size > 0.0)) throw InputError("the marker size must be > 0 metres");
  if (!(min_ratio >= 1.0)) throw InputError("the IPPE error ratio threshold must be >= 1");
}

MarkerDetector::MarkerDetector(const MarkerDetectorOptions& options, const CameraCalibration& k)
    : options_(options), impl_(std::make_unique<Impl>(k)) {
  options.Check();
  const auto info = FindArucoDictionary(options.dictionary);
  impl_->dictionary = cv::aruco::getPredefinedDictionary(static_cast<cv::aruco::PREDEFINED_DICTIONARY_NAME>(info->cv_id));
  impl_->cells = info->cells();
  impl_->params = cv::aruco::DetectorParameters::create();
  impl_->params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_NONE;  // refined below, per marker
  impl_->K = cv::Matx33d(k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
  const float h = static_cast<float>(0.5 * options.marker_size);
  impl_->object = {{-h, h, 0}, {h, h, 0}, {h, -h, 0}, {-h, -h, 0}};  // ArUco corner order
}

MarkerDetector::~MarkerDetector() = default;

std::vector<MarkerObservation> MarkerDetector::Detect(const cv::Mat& grey) const {
  MHSLAM_CHECK(grey.type() == CV_8UC1, "marker detection needs an 8-bit grey image");
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  cv::aruco::detectMarkers(grey, impl_->dictionary, corners, ids, impl_->params);
  std::vector<MarkerObservation> out;
  for (size_t i = 0; i < ids.size(); ++i) {
    std::vector<cv::Point2f>& c = corners[i];
    double side = 0.0;
    for (int k = 0; k < 4; ++k) side += cv::norm(c[k] - c[(k + 1) % 4]);
    side /= 4.0;
    if (side < options_.min_side_px) continue;
    const double cell = side / impl_->cells;
    const int win = std::clamp(static_cast<int>(std::lround(0.4 * cell)), 2, 5);
    cv::cornerSubPix(grey, c, cv::Size(win, win), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::MAX_ITER | cv::TermCriteria::EPS, 30, 0.01));
    std::vector<cv::Point2f> undistorted;
    impl_->undistort.Apply(c, &undistorted);
    std::vector<cv::Mat> rvecs, tvecs;
    cv::Mat errors;
    const int n = cv::solvePnPGeneric(impl_->object, undistorted, impl_->K, cv::noArray(), rvecs, tvecs, false,
                                      cv::SOLVEPNP_IPPE_SQUARE, cv::noArray(), cv::noArray(), errors);
    if (n < 1) continue;
    errors.convertTo(errors, CV_64F);  // OpenCV gives float errors for float object points
    MarkerObservation m;
    m.id = ids[i];
    m.side_px = side;
    for (int k = 0; k < 4; ++k) {
      m.corners_px[k] = Eigen::Vector2d(c[k].x, c[k].y);
      m.corners_undistorted[k] = Eigen::Vector2d(undistorted[k].x, undistorted[k].y);
    }
    for (int s = 0; s < 2; ++s) {
      const int j = std::min(s, n - 1);
      cv::Matx33d R;
      cv::Rodrigues(rvecs[j], R);
      Pose3 T = Pose3::Identity();
      for (int r = 0; r < 3; ++r) {
        for (int col = 0; col < 3; ++col) T.linear()(r, col) = R(r, col);
        T.translation()[r] = tvecs[j].at<double>(r);
      }
      m.T_c_m[s] = T;
      m.error_px[s] = errors.empty() ? 0.0 : errors.at<double>(j);
    }
    if (n < 2) m.error_px[1] = std::numeric_limits<double>::infinity();  // one solution only: unambiguous
    if (m.error_px[1] < m.error_px[0]) {
      std::swap(m.T_c_m[0], m.T_c_m[1]);
      std::swap(m.error_px[0], m.error_px[1]);
    }
    out.push_back(m);
  }
  return out;
}

}  // namespace mhslam::slam
