#include "slam/sequence.h"

#include <cmath>
#include <filesystem>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/file_util.h"

namespace mhslam::slam {
namespace fs = std::filesystem;

Sequence::Sequence(const std::string& folder) : folder_(folder) {
  if (!fs::is_directory(folder)) throw InputError(folder, 0, "is not a sequence folder");
  calibration_ = ReadCalibration((fs::path(folder) / "camera.yaml").string());
  const fs::path rooms = fs::path(folder) / "rooms.yaml";
  if (fs::exists(rooms)) rooms_ = ReadRoomDictionary(rooms.string());

  const std::string list = (fs::path(folder) / "images.txt").string();
  std::istringstream in(ReadFile(list));
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream ls(line);
    FrameRef f;
    std::string stamp;
    ls >> stamp >> f.path;
    try {
      size_t used = 0;
      f.stamp = std::stod(stamp, &used);
      if (used != stamp.size() || !std::isfinite(f.stamp)) throw std::invalid_argument("");
    } catch (const std::exception&) {
      throw InputError(list, number, "expected 'timestamp path', the timestamp '" + stamp + "' is not a number");
    }
    if (f.path.empty()) throw InputError(list, number, "expected 'timestamp path', the path is missing");
    if (!frames_.empty() && !(f.stamp > frames_.back().stamp)) {
      throw InputError(list, number, "timestamps must increase (line " + std::to_string(frames_.back().line) + " has a later or equal one)");
    }
    if (fs::path(f.path).is_relative()) f.path = (fs::path(folder) / f.path).string();
    f.line = number;
    frames_.push_back(f);
  }
  if (frames_.empty()) throw InputError(list, 0, "lists no frames");
}

std::optional<cv::Mat> Sequence::LoadGrey(size_t i, std::string* warning) const {
  const FrameRef& f = frames_.at(i);
  cv::Mat image;
  try {
    image = cv::imread(f.path, cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception&) {
    image.release();
  }
  if (image.empty()) {
    if (warning) *warning = f.path + " (images.txt line " + std::to_string(f.line) + "): cannot read the frame, skipped";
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
