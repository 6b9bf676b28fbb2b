// Reading a sequence folder (DESIGN.md, "A sequence on disk") the way a real camera
// gives it: camera.yaml, images.txt ("timestamp path" a line, paths relative to the
// folder) and, optionally, rooms.yaml. Never groundtruth.txt, gt_map.yaml or lidar.pcd:
// those are for the evaluation only.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/calibration.h"
#include "slam/room_dictionary.h"

namespace mhslam::slam {

struct FrameRef {
  double stamp = 0.0;   // seconds
  std::string path;     // absolute or relative to the working directory
  int line = 0;         // line of images.txt, for messages
};

class Sequence {
 public:
  // Throws InputError (naming the file and line) on a missing or malformed
  // camera.yaml / images.txt / rooms.yaml, unsorted stamps or an empty list.
  explicit Sequence(const std::string& folder);

  const std::string& folder() const { return folder_; }
  const CameraCalibration& calibration() const { return calibration_; }
  const std::optional<RoomDictionary>& rooms() const { return rooms_; }
  size_t size() const { return frames_.size(); }
  const FrameRef& frame(size_t i) const { return frames_[i]; }

  // The frame as 8-bit grey; nullopt (with `warning` set) when it cannot be read or
  // does not match the calibration's image size: the run skips and counts it.
  std::optional<cv::Mat> LoadGrey(size_t i, std::string* warning = nullptr) const;

 private:
  std::string folder_;
  CameraCalibration calibration_;
  std::optional<RoomDictionary> rooms_;
  std::vector<FrameRef> frames_;
};

}  // namespace mhslam::slam
