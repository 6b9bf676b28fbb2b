// Camera calibration in the OpenCV FileStorage YAML that UcoSLAM and ORB-SLAM read
// (camera.yaml of a sequence):
//   image_width, image_height   pixels (int)
//   camera_matrix               3x3 opencv-matrix [fx 0 cx; 0 fy cy; 0 0 1], pixels
//   distortion_coefficients     1x5 (or 5x1; 4 values mean k3 = 0) opencv-matrix,
//                               OpenCV radial-tangential order k1 k2 p1 p2 k3
//   distortion_model            optional: radial-tangential (default; also plumb_bob) or
//                               equidistant (fisheye; the coefficients are k1 k2 k3 k4 0)
//   fps                         frames per second (> 0)
//   rolling_shutter_line_s      optional: readout time of one image row, seconds
#pragma once

#include <array>
#include <optional>
#include <string>

#include <Eigen/Core>

namespace mhslam {

enum class DistortionModel { kRadialTangential, kEquidistant };
const char* DistortionModelName(DistortionModel model);

struct CameraCalibration {
  int image_width = 640;   // pixels
  int image_height = 480;  // pixels
  double fx = 612.41;      // pixels (the defaults are one RealSense D435's colour camera)
  double fy = 610.65;      // pixels
  double cx = 314.25;      // pixels
  double cy = 237.78;      // pixels
  std::array<double, 5> distortion{};  // k1 k2 p1 p2 k3 (OpenCV order), dimensionless;
                                       // equidistant: k1 k2 k3 k4 (cv::fisheye), 0
  DistortionModel distortion_model = DistortionModel::kRadialTangential;
  double fps = 30.0;                   // Hz
  std::optional<double> rolling_shutter_line_s;  // seconds per image row

  Eigen::Matrix3d K() const;
  bool HasDistortion() const;
  // Throws InputError (naming `source` and the field) when a value is out of range.
  void Check(const std::string& source = "calibration") const;
};

// Parses FileStorage YAML text; `name` is used in error messages.
CameraCalibration ParseCalibration(const std::string& text, const std::string& name);
CameraCalibration ReadCalibration(const std::string& path);
std::string FormatCalibration(const CameraCalibration& calib);
// Atomic write (temporary + rename).
void WriteCalibration(const std::string& path, const CameraCalibration& calib);

}  // namespace mhslam
