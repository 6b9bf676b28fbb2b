#include "slam/sequence.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <yaml-cpp/yaml.h>

#include "core/error.h"
#include "core/yaml_reader.h"
#include "core/file_util.h"

namespace mhslam::slam {
namespace fs = std::filesystem;
namespace {

// cam0 of an EuRoC folder: the folder itself, or mav0/ below it.
std::optional<fs::path> EurocCam0(const fs::path& folder) {
  for (const fs::path& c : {folder / "cam0", folder / "mav0" / "cam0"}) {
    if (fs::is_regular_file(c / "data.csv")) return c;
  }
  return std::nullopt;
}

[[noreturn]] void YamlFail(const std::string& name, const YAML::Node& at, const std::string& what) {
  throw InputError(name, YamlLine(at), what);
}

std::vector<double> Numbers(const std::string& name, const YAML::Node& root, const char* key, size_t min_n,
                            size_t max_n) {
  const YAML::Node n = root[key];
  if (!n) throw InputError(name, 0, std::string(key) + ": missing");
  if (!n.IsSequence() || n.size() < min_n || n.size() > max_n) {
    YamlFail(name, n, std::string(key) + ": expected a list of " + std::to_string(min_n) +
                          (max_n > min_n ? " to " + std::to_string(max_n) : std::string()) + " numbers");
  }
  std::vector<double> v;
  for (const auto& e : n) {
    try {
      v.push_back(e.as<double>());
    } catch (const YAML::Exception&) {
      YamlFail(name, e, std::string(key) + ": '" + e.as<std::string>("") + "' is not a number");
    }
  }
  return v;
}

}  // namespace

cv::Mat ToGrey8(const cv::Mat& image) {
  if (image.empty()) return {};
  cv::Mat grey = image;
  if (image.channels() == 3) cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  else if (image.channels() == 4) cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY);
  else if (image.channels() != 1) return {};
  if (grey.depth() == CV_16U) grey.convertTo(grey, CV_8U, 1.0 / 256.0);
  else if (grey.depth() != CV_8U) return {};
  return grey;
}

const char* FolderLayoutName(FolderLayout layout) {
  switch (layout) {
    case FolderLayout::kMhslam: return "mhslam sequence folder";
    case FolderLayout::kTum: return "TUM RGB-D folder";
    case FolderLayout::kEuroc: return "EuRoC folder";
  }
  return "?";
}

std::optional<FolderLayout> DetectFolderLayout(const std::string& folder) {
  const fs::path f(folder);
  if (!fs::is_directory(f)) return std::nullopt;
  if (fs::is_regular_file(f / "images.txt")) return FolderLayout::kMhslam;
  if (fs::is_regular_file(f / "rgb.txt")) return FolderLayout::kTum;
  if (EurocCam0(f)) return FolderLayout::kEuroc;
  return std::nullopt;
}

std::optional<CameraCalibration> TumFreiburgCalibration(int camera) {
  // The TUM RGB-D benchmark's published colour-camera intrinsics (640x480, 30 Hz).
  CameraCalibration c;
  c.image_width = 640;
  c.image_height = 480;
  c.fps = 30.0;
  if (camera == 1) {
    c.fx = 517.3, c.fy = 516.5, c.cx = 318.6, c.cy = 255.3;
    c.distortion = {0.2624, -0.9531, -0.0054, 0.0026, 1.1633};
  } else if (camera == 2) {
    c.fx = 520.9, c.fy = 521.0, c.cx = 325.1, c.cy = 249.7;
    c.distortion = {0.2312, -0.7849, -0.0033, -0.0001, 0.9172};
  } else if (camera == 3) {
    c.fx = 535.4, c.fy = 539.2, c.cx = 320.1, c.cy = 247.6;
    c.distortion = {};
  } else {
    return std::nullopt;
  }
  return c;
}

CameraCalibration ReadEurocSensorYaml(const std::string& path) {
  std::string text = ReadFile(path);
  // OpenCV-style "%YAML:1.0" directives are not YAML 1.2: blank them (keeping lines).
  for (size_t pos = 0; pos < text.size();) {
    const size_t end = text.find('\n', pos);
    if (text[pos] == '%') std::fill(text.begin() + static_cast<std::ptrdiff_t>(pos), end == std::string::npos ? text.end() : text.begin() + static_cast<std::ptrdiff_t>(end), ' ');
    if (end == std::string::npos) break;
    pos = end + 1;
  }
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(path, e.mark.line >= 0 ? e.mark.line + 1 : 0, "not valid YAML: " + e.msg);
  }
  if (!root.IsMap()) throw InputError(path, 0, "expected an EuRoC sensor.yaml (intrinsics, resolution, ...)");
  const auto model = root["camera_model"] ? root["camera_model"].as<std::string>("") : std::string("pinhole");
  if (model != "pinhole") YamlFail(path, root["camera_model"], "camera_model: only 'pinhole' is supported, not '" + model + "'");
  const auto dmodel = root["distortion_model"] ? root["distortion_model"].as<std::string>("") : std::string("radial-tangential");
  if (dmodel != "radial-tangential" && dmodel != "radtan" && dmodel != "plumb_bob") {
    YamlFail(path, root["distortion_model"], "distortion_model: only radial-tangential is supported, not '" + dmodel + "'");
  }
  const auto k = Numbers(path, root, "intrinsics", 4, 4);
  const auto r = Numbers(path, root, "resolution", 2, 2);
  CameraCalibration c;
  c.fx = k[0], c.fy = k[1], c.cx = k[2], c.cy = k[3];
  c.image_width = static_cast<int>(r[0]);
  c.image_height = static_cast<int>(r[1]);
  if (root["distortion_coefficients"]) {
    const auto d = Numbers(path, root, "distortion_coefficients", 4, 5);
    c.distortion = {};
    for (size_t i = 0; i < d.size(); ++i) c.distortion[i] = d[i];
  }
  if (const YAML::Node rate = root["rate_hz"]) {
    try {
      c.fps = rate.as<double>();
    } catch (const YAML::Exception&) {
      YamlFail(path, rate, "rate_hz: expected a number (frames per second)");
    }
  }
  c.Check(path);
  return c;
}

Sequence::Sequence(const std::string& folder, const FolderOverrides& overrides) : folder_(folder) {
  if (!fs::is_directory(folder)) throw InputError(folder, 0, "is not a folder");
  const auto layout = DetectFolderLayout(folder);
  if (!layout) {
    throw InputError(folder, 0,
                     "is not an image folder mhslam reads: expected images.txt + camera.yaml (mhslam), rgb.txt "
                     "(TUM RGB-D) or cam0/data.csv (EuRoC)");
  }
  *this = Sequence(folder, *layout, overrides);
}

Sequence::Sequence(const std::string& folder, FolderLayout layout, const FolderOverrides& overrides)
    : folder_(folder), layout_(layout) {
  if (!fs::is_directory(folder)) throw InputError(folder, 0, "is not a folder");
  const fs::path f(folder);
  const auto folder_calibration = [&](const fs::path& p) -> bool {
    if (!fs::is_regular_file(p)) return false;
    calibration_ = ReadCalibration(p.string());
    return true;
  };
  switch (layout) {
    case FolderLayout::kMhslam:
      list_ = (f / "images.txt").string();
      if (overrides.calibration.empty()) calibration_ = ReadCalibration((f / "camera.yaml").string());
      ReadList(' ', 1.0);
      break;
    case FolderLayout::kTum: {
      list_ = (f / "rgb.txt").string();
      if (overrides.calibration.empty() && !folder_calibration(f / "camera.yaml")) {
        const std::string name = fs::absolute(f).lexically_normal().string();
        std::optional<CameraCalibration> c;
        for (int cam = 1; cam <= 3 && !c; ++cam) {
          if (name.find("freiburg" + std::to_string(cam)) != std::string::npos) c = TumFreiburgCalibration(cam);
        }
        if (!c) {
          throw InputError(folder, 0,
                           "TUM RGB-D folder without a calibration: give --calib camera.yaml (or name the folder "
                           "after its Freiburg camera, e.g. rgbd_dataset_freiburg2_desk)");
        }
        calibration_ = *c;
      }
      ReadList(' ', 1.0);
      break;
    }
    case FolderLayout::kEuroc: {
      const auto cam0 = EurocCam0(f);
      if (!cam0) throw InputError(folder, 0, "EuRoC folder without cam0/data.csv (or mav0/cam0/data.csv)");
      list_ = (*cam0 / "data.csv").string();
      if (overrides.calibration.empty()) {
        const fs::path sensor = *cam0 / "sensor.yaml";
        if (!fs::is_regular_file(sensor)) {
          throw InputError(sensor.string(), 0, "missing: the EuRoC camera calibration (or give --calib camera.yaml)");
        }
        calibration_ = ReadEurocSensorYaml(sensor.string());
      }
      ReadList(',', 1e-9);
      break;
    }
  }
  if (!overrides.calibration.empty()) calibration_ = ReadCalibration(overrides.calibration);
  if (!overrides.rooms.empty()) {
    rooms_ = ReadRoomDictionary(overrides.rooms);
  } else if (fs::is_regular_file(f / "rooms.yaml")) {
    rooms_ = ReadRoomDictionary((f / "rooms.yaml").string());
  }
}

void Sequence::ReadList(char separator, double stamp_unit) {
  const fs::path base = layout_ == FolderLayout::kEuroc ? fs::path(list_).parent_path() / "data" : fs::path(folder_);
  const char* form = separator == ',' ? "'timestamp_ns,filename'" : "'timestamp path'";
  std::istringstream in(ReadFile(list_));
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    if (separator != ' ') std::replace(line.begin(), line.end(), separator, ' ');
    std::istringstream ls(line);
    FrameRef fr;
    std::string stamp;
    ls >> stamp >> fr.path;
    try {
      size_t used = 0;
      if (stamp_unit == 1.0) {
        fr.stamp = std::stod(stamp, &used);
      } else {  // integer nanoseconds: exact to the double's precision
        const long long ns = std::stoll(stamp, &used);
        fr.stamp = static_cast<double>(ns / 1000000000LL) + static_cast<double>(ns % 1000000000LL) * stamp_unit;
      }
      if (used != stamp.size() || !std::isfinite(fr.stamp)) throw std::invalid_argument("");
    } catch (const std::exception&) {
      throw InputError(list_, number, std::string("expected ") + form + ", the timestamp '" + stamp + "' is not a number");
    }
    if (fr.path.empty()) throw InputError(list_, number, std::string("expected ") + form + ", the path is missing");
    if (!frames_.empty() && !(fr.stamp > frames_.back().stamp)) {
      throw InputError(list_, number,
                       "timestamps must increase (line " + std::to_string(frames_.back().line) + " has a later or equal one)");
    }
    if (fs::path(fr.path).is_relative()) fr.path = (base / fr.path).string();
    fr.line = number;
    frames_.push_back(fr);
  }
  if (frames_.empty()) throw InputError(list_, 0, "lists no frames");
}

std::optional<cv::Mat> Sequence::LoadGrey(size_t i, std::string* warning) const {
  const FrameRef& f = frames_.at(i);
  cv::Mat image;
  try {
    image = ToGrey8(cv::imread(f.path, cv::IMREAD_UNCHANGED));
  } catch (const cv::Exception&) {
    image.release();
  }
  if (image.empty()) {
    if (warning) {
      *warning = f.path + " (" + fs::path(list_).filename().string() + " line " + std::to_string(f.line) +
                 "): cannot read the frame, skipped";
    }
    return std::nullopt;
  }
  if (image.cols != calibration_.image_width || image.rows != calibration_.image_height) {
    if (warning) {
      *warning = f.path + ": " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                 " does not match the calibration's " + std::to_string(calibration_.image_width) + "x" +
                 std::to_string(calibration_.image_height) + ", skipped";
    }
    return std::nullopt;
  }
  return image;
}

}  // namespace mhslam::slam
