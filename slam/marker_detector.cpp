#include "slam/marker_detector.h"

#include "slam/undistort.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>

#include <Eigen/Eigenvalues>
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
  std::array<float, 256> linear{};  // 8-bit value -> linear intensity (the tone curve undone)
};

namespace {

// Bilinear lookup of the linear intensity at (x, y); false outside the image.
bool LinearAt(const cv::Mat& grey, const std::array<float, 256>& linear, double x, double y, double* out) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= grey.cols || y0 + 1 >= grey.rows) return false;
  const double ax = x - x0, ay = y - y0;
  const uint8_t* r0 = grey.ptr<uint8_t>(y0);
  const uint8_t* r1 = grey.ptr<uint8_t>(y0 + 1);
  *out = (1 - ay) * ((1 - ax) * linear[r0[x0]] + ax * linear[r0[x0 + 1]]) +
         ay * ((1 - ax) * linear[r1[x0]] + ax * linear[r1[x0 + 1]]);
  return true;
}

// A line through `point` along the unit vector `dir`.
struct EdgeLine {
  Eigen::Vector2d point, dir;
};

// The black border's side from a to b (the marker's centre on the `inward` side) fitted
// as a line through its edge points: across the side, every half pixel along it, where
// the linear intensity crosses halfway between the border's black (`inner` px inside)
// and the margin's white (`outer` px outside). For a blur symmetric in linear intensity
// (optics, antialiasing, motion over the exposure) that crossing is the true edge.
std::optional<EdgeLine> FitEdge(const cv::Mat& grey, const std::array<float, 256>& linear,
                                const PixelUndistorter& undistort, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                                const Eigen::Vector2d& inward, double inner, double outer, double skip) {
  const double length = (b - a).norm();
  const Eigen::Vector2d d = (b - a) / length;
  Eigen::Vector2d n(-d.y(), d.x());
  if (n.dot(inward - a) > 0) n = -n;  // outward
  constexpr double kStep = 0.25;
  const int samples = static_cast<int>(std::floor((inner + outer) / kStep)) + 1;
  std::vector<double> profile(static_cast<size_t>(samples));
  std::vector<Eigen::Vector2d> edge;
  for (double t = skip; t <= length - skip; t += 0.5) {
    const Eigen::Vector2d s = a + t * d;
    bool inside = true;
    for (int i = 0; i < samples && inside; ++i) {
      const Eigen::Vector2d q = s + (-inner + i * kStep) * n;
      inside = LinearAt(grey, linear, q.x(), q.y(), &profile[static_cast<size_t>(i)]);
    }
    if (!inside) continue;
    const double lo = 0.5 * (profile[0] + profile[1]);
    const double hi = 0.5 * (profile[static_cast<size_t>(samples - 1)] + profile[static_cast<size_t>(samples - 2)]);
    if (hi - lo < 0.1 * hi) continue;  // no contrast: occluded, or not the border
    const double mid = 0.5 * (lo + hi);
    // the crossing nearest to the side's present estimate
    double best = std::numeric_limits<double>::infinity();
    for (int i = 0; i + 1 < samples; ++i) {
      const double p0 = profile[static_cast<size_t>(i)], p1 = profile[static_cast<size_t>(i + 1)];
      if (!(p0 < mid && p1 >= mid)) continue;
      const double o = -inner + (i + (mid - p0) / (p1 - p0)) * kStep;
      if (std::abs(o) < std::abs(best)) best = o;
    }
    if (std::isfinite(best)) edge.push_back(s + best * n);
  }
  constexpr size_t kMinPoints = 6;
  if (edge.size() < kMinPoints) return std::nullopt;
  // Straight in the undistorted image only.
  std::vector<cv::Point2f> distorted, undistorted;
  for (const auto& e : edge) distorted.emplace_back(static_cast<float>(e.x()), static_cast<float>(e.y()));
  undistort.Apply(distorted, &undistorted);
  for (size_t i = 0; i < edge.size(); ++i) edge[i] = Eigen::Vector2d(undistorted[i].x, undistorted[i].y);
  // Total least squares, then once more without the points off by more than 0.5 px.
  const auto fit = [](const std::vector<Eigen::Vector2d>& pts) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& p : pts) mean += p;
    mean /= static_cast<double>(pts.size());
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (const auto& p : pts) cov += (p - mean) * (p - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
    return EdgeLine{mean, eig.eigenvectors().col(1)};
  };
  EdgeLine line = fit(edge);
  const Eigen::Vector2d normal(-line.dir.y(), line.dir.x());
  std::vector<Eigen::Vector2d> kept;
  for (const auto& p : edge) {
    if (std::abs(normal.dot(p - line.point)) <= 0.5) kept.push_back(p);
  }
  if (kept.size() < kMinPoints) return std::nullopt;
  return fit(kept);
}

std::optional<Eigen::Vector2d> Intersect(const EdgeLine& l1, const EdgeLine& l2) {
  Eigen::Matrix2d A;
  A.col(0) = l1.dir;
  A.col(1) = -l2.dir;
  if (std::abs(A.determinant()) < 0.2) return std::nullopt;  // sides within ~12 degrees of parallel
  const Eigen::Vector2d st = A.colPivHouseholderQr().solve(l2.point - l1.point);
  return l1.point + st.x() * l1.dir;
}

// The corners as the crossings of the four sides fitted by FitEdge (in the undistorted
// image): twice, the second time from the first's corners. Unchanged when a side cannot
// be fitted or a corner would move more than 1.5 px (the detection is not the clean
// quadrilateral it should be).
bool RefineCornersByEdges(const cv::Mat& grey, const std::array<float, 256>& linear, const PixelUndistorter& undistort,
                          int cells, std::vector<cv::Point2f>* corners) {
  std::array<Eigen::Vector2d, 4> c;
  for (int k = 0; k < 4; ++k) c[k] = Eigen::Vector2d((*corners)[k].x, (*corners)[k].y);
  const std::array<Eigen::Vector2d, 4> start = c;
  std::vector<cv::Point2f> found(4);
  for (int pass = 0; pass < 2; ++pass) {
    const Eigen::Vector2d centre = 0.25 * (c[0] + c[1] + c[2] + c[3]);
    std::array<EdgeLine, 4> sides;
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector2d& a = c[k];
      const Eigen::Vector2d& b = c[(k + 1) % 4];
      const double cell = (b - a).norm() / cells;
      // inside, within the black border cell; outside, within the white margin
      const double inner = std::clamp(0.6 * cell, 1.0, 4.0), outer = std::clamp(cell, 1.5, 5.0);
      const auto side = FitEdge(grey, linear, undistort, a, b, centre, inner, outer, std::max(1.5, 0.5 * cell));
      if (!side) return false;
      sides[k] = *side;
    }
    for (int k = 0; k < 4; ++k) {
      const auto p = Intersect(sides[(k + 3) % 4], sides[k]);
      if (!p) return false;
      found[k] = cv::Point2f(static_cast<float>(p->x()), static_cast<float>(p->y()));
    }
    std::vector<cv::Point2f> distorted;
    undistort.Distort(found, &distorted);
    for (int k = 0; k < 4; ++k) {
      c[k] = Eigen::Vector2d(distorted[k].x, distorted[k].y);
      if ((c[k] - start[k]).norm() > 1.5) return false;
    }
  }
  for (int k = 0; k < 4; ++k) (*corners)[k] = cv::Point2f(static_cast<float>(c[k].x()), static_cast<float>(c[k].y()));
  return true;
}

}  // namespace

void MarkerDetectorOptions::Check() const {
  if (!FindArucoDictionary(dictionary)) throw InputError("unknown ArUco dictionary '" + dictionary + "'");
  if (!(marker_size > 0.0)) throw InputError("the marker size must be > 0 metres");
  if (!(min_ratio >= 1.0)) throw InputError("the IPPE error ratio threshold must be >= 1");
  if (!(gamma >= 1.0 && gamma <= 3.0)) {
    throw InputError("the camera's tone curve exponent (marker gamma) must be in [1, 3], not " + std::to_string(gamma));
  }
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
  for (size_t v = 0; v < impl_->linear.size(); ++v) {
    impl_->linear[v] = static_cast<float>(std::pow(static_cast<double>(v) / 255.0, options.gamma));
  }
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
    if (options_.edge_refinement) RefineCornersByEdges(grey, impl_->linear, impl_->undistort, impl_->cells, &c);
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
