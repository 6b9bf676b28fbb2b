#include "core/calibration.h"

#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/core/persistence.hpp>
#include <yaml-cpp/yaml.h>

#include "core/error.h"
#include "core/file_util.h"
#include "core/yaml_reader.h"

namespace mhslam {
namespace {

std::string Num(double v) {
  std::string s;
  AppendDouble(&s, v);
  return s;
}

// camera.yaml is read with yaml-cpp, not cv::FileStorage: OpenCV 4.6's parser hangs
// on some malformed files and lets std::length_error out on others (both found by
// fuzzing), and a reader of other people's files must do neither. The format is
// FileStorage's YAML all the same: "%YAML:1.0", scalars, !!opencv-matrix maps.
YAML::Node Required(const YAML::Node& root, const char* key, const char* expected, const std::string& name) {
  const YAML::Node node = root[key];
  if (!node || node.IsNull()) {
    throw InputError(name, 0, std::string("missing key '") + key + "' (expected " + expected + ")");
  }
  return node;
}

int Line(const YAML::Node& n) { return YamlLine(n); }

bool Scalar(const YAML::Node& n, double* v) {
  return n.IsScalar() && YAML::convert<double>::decode(n, *v);
}

int ReadInt(const YAML::Node& root, const char* key, const std::string& name) {
  const YAML::Node node = Required(root, key, "an integer", name);
  double v = 0.0;
  if (Scalar(node, &v) && std::isfinite(v) && v == std::floor(v) && std::abs(v) < 1e9) return static_cast<int>(v);
  throw InputError(name, Line(node), std::string("key '") + key + "': expected an integer");
}

double ReadReal(const YAML::Node& node, const char* key, const std::string& name) {
  double v = 0.0;
  if (!Scalar(node, &v)) throw InputError(name, Line(node), std::string("key '") + key + "': expected a number");
  if (!std::isfinite(v)) throw InputError(name, Line(node), std::string("key '") + key + "' is not finite");
  return v;
}

struct Matrix {
  int rows = 0, cols = 0;
  std::vector<double> data;  // row-major
  double at(int r, int c) const { return data[static_cast<size_t>(r * cols + c)]; }
};

// An !!opencv-matrix {rows, cols, dt, data: [...]} or a plain sequence (one row).
Matrix ReadMatrix(const YAML::Node& root, const char* key, const char* expected, const std::string& name) {
  const YAML::Node node = Required(root, key, expected, name);
  const auto fail = [&](const std::string& why) {
    throw InputError(name, Line(node), std::string("key '") + key + "': expected " + expected + (why.empty() ? "" : " (" + why + ")"));
  };
  Matrix m;
  YAML::Node data;
  if (node.IsSequence()) {
    data = node;
    m.rows = 1;
    m.cols = static_cast<int>(node.size());
  } else if (node.IsMap()) {
    double rows = 0, cols = 0;
    if (!Scalar(node["rows"], &rows) || !Scalar(node["cols"], &cols) || rows != std::floor(rows) ||
        cols != std::floor(cols) || rows < 1 || cols < 1 || rows * cols > 1e6) {
      fail("rows and cols must be positive integers");
    }
    m.rows = static_cast<int>(rows), m.cols = static_cast<int>(cols);
    data = node["data"];
    if (!data || !data.IsSequence()) fail("no data sequence");
    if (data.size() != static_cast<size_t>(m.rows) * static_cast<size_t>(m.cols)) {
      fail(std::to_string(data.size()) + " values for " + std::to_string(m.rows) + "x" + std::to_string(m.cols));
    }
  } else {
    fail("");
  }
  if (m.rows * m.cols == 0) fail("no values");
  for (size_t i = 0; i < data.size(); ++i) {
    double v = 0.0;
    if (!Scalar(data[i], &v)) fail("value " + std::to_string(i + 1) + " is not a number");
    if (!std::isfinite(v)) {
      throw InputError(name, Line(node), std::string("key '") + key + "': value (" + std::to_string(i / m.cols) + "," +
                                             std::to_string(i % m.cols) + ") is not finite");
    }
    m.data.push_back(v);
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
  // OpenCV's "%YAML:1.0" is no YAML directive: blanked (keeping the line numbers).
  std::string doc = text;
  if (doc.rfind("%YAML", 0) == 0) doc.replace(0, std::min(doc.find('\n'), doc.size()), "#");
  const YAML::Node fs = ParseYaml(doc, name);
  if (!fs.IsMap()) throw InputError(name, 0, "not a camera calibration (expected a map of keys: image_width, camera_matrix, ...)");

  CameraCalibration calib;
  calib.image_width = ReadInt(fs, "image_width", name);
  calib.image_height = ReadInt(fs, "image_height", name);

  const Matrix K = ReadMatrix(fs, "camera_matrix", "a 3x3 opencv-matrix", name);
  if (K.rows != 3 || K.cols != 3) {
    throw InputError(name, 0, "key 'camera_matrix': expected a 3x3 matrix, got " +
                                  std::to_string(K.rows) + "x" + std::to_string(K.cols));
  }
  if (K.at(0, 1) != 0.0 || K.at(1, 0) != 0.0 || K.at(2, 0) != 0.0 || K.at(2, 1) != 0.0 || K.at(2, 2) != 1.0) {
    throw InputError(name, 0,
                     "key 'camera_matrix': expected [fx 0 cx; 0 fy cy; 0 0 1] (no skew, last row 0 0 1)");
  }
  calib.fx = K.at(0, 0);
  calib.fy = K.at(1, 1);
  calib.cx = K.at(0, 2);
  calib.cy = K.at(1, 2);

  const Matrix D = ReadMatrix(fs, "distortion_coefficients", "a 1x5 opencv-matrix k1 k2 p1 p2 k3", name);
  const int n = static_cast<int>(D.data.size());
  if ((D.rows != 1 && D.cols != 1) || n < 4) {
    throw InputError(name, 0, "key 'distortion_coefficients': expected 4 or 5 values (k1 k2 p1 p2 [k3]), got " +
                                  std::to_string(D.rows) + "x" + std::to_string(D.cols));
  }
  for (int i = 0; i < n; ++i) {
    const double v = D.data[static_cast<size_t>(i)];
    if (i < 5) {
      calib.distortion[i] = v;
    } else if (v != 0.0) {
      throw InputError(name, 0, "key 'distortion_coefficients': coefficient " + std::to_string(i + 1) +
                                    " is non-zero, but only the 5-parameter model k1 k2 p1 p2 k3 is supported");
    }
  }

  const YAML::Node dm = fs["distortion_model"];
  if (dm && !dm.IsNull()) {
    const std::string model = dm.IsScalar() ? dm.Scalar() : std::string("(not a string)");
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
  const YAML::Node rs = fs["rolling_shutter_line_s"];
  if (rs && !rs.IsNull()) calib.rolling_shutter_line_s = ReadReal(rs, "rolling_shutter_line_s", name);
  calib.Check(name);
  return calib;
}

}  // namespace

CameraCalibration ParseCalibration(const std::string& text, const std::string& name) {
  try {
    return ParseCalibrationOrThrow(text, name);
  } catch (const YAML::Exception& e) {
    throw InputError(name, e.mark.line >= 0 ? e.mark.line + 1 : 0, "not a valid camera.yaml: " + e.msg);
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
