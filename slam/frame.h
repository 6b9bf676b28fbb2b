// One processed camera frame: ORB keypoints (undistorted), their descriptors, the
// markers seen, and a grid over the image for radius searches. The front end fills
// it without any map state, so it can run ahead of tracking on another thread.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/calibration.h"
#include "slam/marker_detector.h"

namespace mhslam::slam {

using Descriptor = std::array<uint64_t, 4>;  // 256-bit ORB

// Set bits of a word, written out (SWAR) rather than as __builtin_popcountll: on an
// x86-64 build without POPCNT the builtin is a call into libgcc, which took 42 % of a
// run lost half the time (relocalisation matches every keypoint against every point).
// GCC and Clang turn this form into the POPCNT instruction where it is enabled (slam/ is
// built with -mpopcnt on x86-64: MHSLAM_POPCNT) and into 12 inline operations elsewhere,
// so every translation unit has the same definition.
inline int Popcount64(uint64_t x) {
  x = x - ((x >> 1) & 0x5555555555555555ULL);
  x = (x & 0x3333333333333333ULL) + ((x >> 2) & 0x3333333333333333ULL);
  x = (x + (x >> 4)) & 0x0f0f0f0f0f0f0f0fULL;
  return static_cast<int>((x * 0x0101010101010101ULL) >> 56);
}

inline int HammingDistance(const Descriptor& a, const Descriptor& b) {
  return Popcount64(a[0] ^ b[0]) + Popcount64(a[1] ^ b[1]) + Popcount64(a[2] ^ b[2]) + Popcount64(a[3] ^ b[3]);
}

// Throws InputError when this build uses an instruction the CPU lacks (POPCNT with
// MHSLAM_POPCNT), instead of dying of SIGILL in the first descriptor match.
void CheckCpuSupportsBuild();

// Pyramid scale per level (as the ORB extractor builds it): level l has
// scale^l; a keypoint's measurement sigma is its level's scale in pixels.
struct ScalePyramid {
  std::vector<double> scale, sigma2, inv_sigma2;
  ScalePyramid(int levels, double factor);
  int levels() const { return static_cast<int>(scale.size()); }
};

// The pinhole model of the undistorted image (distortion is removed from points).
struct PinholeCamera {
  double fx, fy, cx, cy;
  int width, height;
  explicit PinholeCamera(const CameraCalibration& c)
      : fx(c.fx), fy(c.fy), cx(c.cx), cy(c.cy), width(c.image_width), height(c.image_height) {}
  Eigen::Vector2d Project(const Eigen::Vector3d& p_c) const {
    return {fx * p_c.x() / p_c.z() + cx, fy * p_c.y() / p_c.z() + cy};
  }
  Eigen::Vector3d Bearing(const Eigen::Vector2d& px) const {  // z = 1
    return {(px.x() - cx) / fx, (px.y() - cy) / fy, 1.0};
  }
  bool Inside(const Eigen::Vector2d& px, double border = 0.0) const {
    return px.x() >= border && px.y() >= border && px.x() < width - border && px.y() < height - border;
  }
};

struct FrameFeatures {
  std::vector<Eigen::Vector2d> points;  // undistorted pixel coordinates
  std::vector<int> octave;              // pyramid level of each keypoint
  std::vector<float> angle;             // degrees, as cv::KeyPoint
  std::vector<Descriptor> descriptors;
  std::vector<MarkerObservation> markers;
  size_t size() const { return points.size(); }
};

// Uniform grid of keypoint indices for radius queries.
class FeatureGrid {
 public:
  FeatureGrid() = default;
  FeatureGrid(const std::vector<Eigen::Vector2d>& points, int width, int height, int cell_px = 16);
  // Indices of keypoints within `radius` pixels of (x, y) (box test, then exact).
  void Query(const std::vector<Eigen::Vector2d>& points, double x, double y, double radius,
             std::vector<int>* out) const;

 private:
  int cell_ = 16, cols_ = 0, rows_ = 0;
  std::vector<std::vector<int>> cells_;
};

}  // namespace mhslam::slam
