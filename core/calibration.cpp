#include "core/calibration.h"

#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/core/persistence.hpp>

#include "core/error.h"
#include "core/file_util.h"

namespace mhslam {
namespace {

std::string Num(double v) {
  std::string s;
  AppendDouble(&s, v);
  return s;
}

cv::FileNode Required(const cv::FileStorage& fs, const char* key, const char* expected,
                      const std::string& name) {
  cv::FileNode node = fs[key];
  if (node.empty() || node.isNone()) {
    throw InputError(name, 0, std::string("missing key '") + key + "' (expected " + expected + ")");
  }
  return node;
}

int ReadInt(const cv::FileStorage& fs, const char* key, const std::string& name) {
  const cv::FileNode node = Required(fs, key, "an integer", name);
  if (node.isInt()) return static_cast<int>(node);
  if (node.isReal()) {
    const double v = static_cast<double>(node);
    if (std::isfinite(v) && v == std::floor(v) && std::abs(v) < 1e9) return static_cast<int>(v);
  }
  throw InputError(name, 0, std::string("key '") + key + "': expected an integer");
}

double ReadReal(const cv::FileNode& node, const char* key, const std::string& name) {
  if (!node.isInt() && !node.isReal()) {
    throw InputError(name, 0, std::string("key '") + key + "': expected a number");
  }
  const double v = static_cast<double>(node);
  if (!std::isfinite(v)) throw InputError(name, 0, std::string("key '") + key + "' is not finite");
  return v;
}

cv::Mat ReadMatrix(const cv::FileStorage& fs, const char* key, const char* expected,
                   const std::string& name) {
  const cv::FileNode node = Required(fs, key, expected, name);
  cv::Mat m;
  try {
    if (node.isSeq()) {
      std::vector<double> values;
      node >> values;
      m = cv::Mat(values, true).reshape(1, 1);
    } else {
      node >> m;
    }
  } catch (const cv::Exception& e) {
    throw InputError(name, 0, std::string("key '") + key + "': expected " + expected + " (" + e.err + ")");
  }
  if (m.empty() || m.channels() != 1) {
    throw InputError(name, 0, std::string("key '") + key + "': expected " + expected);
  }
  m.convertTo(m, CV_64F);
  for (int r = 0; r < m.rows; ++r) {
    for (int c = 0; c < m.cols; ++c) {
      if (!std::isfinite(m.at<double>(r, c))) {
        throw InputError(name, 0, std::string("key '") + key + "': value (" + std::to_string(r) +
                                      "," + std::to_string(c) + ") is not finite");
      }
    }
  }
  return m;
}

}  // namespace

Eigen::Matrix3d CameraCalibration::K() const {
  Eigen::Matrix3d K;
  K << fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0;
  return K;
}

const char* DistortionModelName(DistortionModel model) {
  return model == DistortionModel::kEquidistant ? "equidistant" : "radial-tangential";
}

bool CameraCalibration::HasDistortion() const {
  for (double d : distortion) {
    if (d != 0.0) return true;
  }
  return false;
}

void CameraCalibration::Check(const std::string& source) const {
  auto fail = [&](const std::string& what) { throw InputError(source, 0, what); };
  if (image_width <= 0 || image_width > 65536) fail("image_width must be in 1..65536, got " + std::to_string(image_width));
  if (image_height <= 0 || image_height > 65536) fail("image_height must be in 1..65536, got " + std::to_string(image_height));
  if (!(fx > 0.0) || !std::isfinite(fx)) fail("camera_matrix: fx must be positive, got " + Num(fx));
  if (!(fy > 0.0) || !std::isfinite(fy)) fail("camera_matrix: fy must be positive, got " + Num(fy));
  if (!std::isfinite(cx) || !std::isfinite(cy)) fail("camera_matrix: cx, cy must be finite");
  for (double d : distortion) {
    if (!std::isfinite(d)) fail("distortion_coefficients must be finite");
  }
  if (!(fps > 0.0) || !std::isfinite(fps)) fail("fps must be positive, got " + Num(fps));
  if (rolling_shutter_line_s && !(*rolling_shutter_line_s >= 0.0 && *rolling_shutter_line_s < 1.0)) {
    fail("rolling_shutter_line_s must be in [0, 1) seconds, got " + Num(*rolling_shutter_line_s));
  }
}

namespace {

CameraCalibration ParseCalibrationOrThrow(const std::string& text, const std::string& name) {
  cv::FileStorage fs;
  try {
    // OpenCV needs the YAML directive to tell YAML from XML/JSON in memory.
    const bool has_directive = text.rfind("%YAML", 0) == 0;
    const std::string doc = has_directive ? text : "%YAML:1.0\n" + text;
    fs.open(doc, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  } catch (const cv::Exception& e) {
    throw InputError(name, 0, "not a valid OpenCV FileStorage YAML file: " + e.err);
  }
  if (!fs.isOpened()) throw InputError(name, 0, "not a valid OpenCV FileStorage YAML file");

  CameraCalibration calib;
  calib.image_width = ReadInt(fs, "image_width", name);
  calib.image_height = ReadInt(fs, "image_height", name);

  const cv::Mat K = ReadMatrix(fs, "camera_matrix", "a 3x3 opencv-matrix", name);
  if (K.rows != 3 || K.cols != 3) {
    throw InputError(name, 0, "key 'camera_matrix': expected a 3x3 matrix, got " +
                                  std::to_string(K.rows) + "x" + std::to_string(K.cols));
  }
  if (K.at<double>(0, 1) != 0.0 || K.at<double>(1, 0) != 0.0 || K.at<double>(2, 0) != 0.0 ||
      K.at<double>(2, 1) != 0.0 || K.at<double>(2, 2) != 1.0) {
    throw InputError(name, 0,
                     "key 'camera_matrix': expected [fx 0 cx; 0 fy cy; 0 0 1] (no skew, last row 0 0 1)");
  }
  calib.fx = K.at<double>(0, 0);
  calib.fy = K.at<double>(1, 1);
  calib.cx = K.at<double>(0, 2);
  calib.cy = K.at<double>(1, 2);

  const cv::Mat D = ReadMatrix(fs, "distortion_coefficients",
                               "a 1x5 opencv-matrix k1 k2 p1 p2 k3", name);
  const int n = static_cast<int>(D.total());
  if ((D.rows != 1 && D.cols != 1) || n < 4) {
    throw InputError(name, 0, "key 'distortion_coefficients': expected 4 or 5 values (k1 k2 p1 p2 [k3]), got " +
                                  std::to_string(D.rows) + "x" + std::to_string(D.cols));
  }
  const cv::Mat flat = D.reshape(1, 1);
  for (int i = 0; i < n; ++i) {
    const double v = flat.at<double>(0, i);
    if (i < 5) {
      calib.distortion[i] = v;
    } else if (v != 0.0) {
      throw InputError(name, 0, "key 'distortion_coefficients': coefficient " + std::to_string(i + 1) +
                                    " is non-zero, but only the 5-parameter model k1 k2 p1 p2 k3 is supported");
    }
  }

  const cv::FileNode dm = fs["distortion_model"];
  if (!dm.empty() && !dm.isNone()) {
    const std::string model = dm.isString() ? static_cast<std::string>(dm) : std::string("(not a string)");
    if (model == "radial-tangential" || model == "plumb_bob" || model == "radtan") {
      calib.distortion_model = DistortionModel::kRadialTangential;
    } else if (model == "equidistant" || model == "fisheye") {
      calib.distortion_model = DistortionModel::kEquidistant;
      if (calib.distortion[4] != 0.0) {
        throw InputError(name, 0, "key 'distortion_coefficients': the equidistant model has 4 coefficients (k1 k2 k3 k4)");
      }
    } else {
      throw InputError(name, 0, "key 'distortion_model': expected radial-tangential (plumb_bob) or equidistant, got '" +
                                    model + "'");
    }
  }
  calib.fps = ReadReal(Required(fs, "fps", "a number (frames per second)", name), "fps", name);
  const cv::FileNode rs = fs["rolling_shutter_line_s"];
  if (!rs.empty() && !rs.isNone()) calib.rolling_shutter_line_s = ReadReal(rs, "rolling_shutter_line_s", name);
  calib.Check(name);
  return calib;
}

}  // namespace

CameraCalibration ParseCalibration(const std::string& text, const std::string& name) {
  // OpenCV's parser lets more than cv::Exception out on some malformed files (a
  // std::length_error was found by fuzzing): all of it is bad input.
  try {
    return ParseCalibrationOrThrow(text, name);
  } catch (const InputError&) {
    throw;
  } catch (const cv::Exception& e) {
    throw InputError(name, 0, "not a valid OpenCV FileStorage YAML file: " + e.err);
  } catch (const std::exception& e) {
    throw InputError(name, 0, std::string("not a valid OpenCV FileStorage YAML file (") + e.what() + ")");
  }
}

CameraCalibration ReadCalibration(const std::string& path) { return ParseCalibration(ReadFile(path), path); }

std::string FormatCalibration(const CameraCalibration& calib) {
  calib.Check();
  cv::FileStorage fs(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  fs << "image_width" << calib.image_width;
  fs << "image_height" << calib.image_height;
  const cv::Mat K = (cv::Mat_<double>(3, 3) << calib.fx, 0.0, calib.cx, 0.0, calib.fy, calib.cy, 0.0, 0.0, 1.0);
  fs << "camera_matrix" << K;
  cv::Mat D(1, 5, CV_64F);
  for (int i = 0; i < 5; ++i) D.at<double>(0, i) = calib.distortion[i];
  fs << "distortion_coefficients" << D;
  if (calib.distortion_model != DistortionModel::kRadialTangential) {
    fs << "distortion_model" << DistortionModelName(calib.distortion_model);
  }
  fs << "fps" << calib.fps;
  if (calib.rolling_shutter_line_s) fs << "rolling_shutter_line_s" << *calib.rolling_shutter_line_s;
  return fs.releaseAndGetString();
}

void WriteCalibration(const std::string& path, const CameraCalibration& calib) {
  WriteFileAtomic(path, FormatCalibration(calib));
}

}  // namespace mhslam
