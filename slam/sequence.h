// Image folders as a real camera (or a public dataset) gives them, read the same way:
//   - mhslam sequence folder (DESIGN.md, "A sequence on disk"): camera.yaml, images.txt
//     ("timestamp path" a line, paths relative to the folder), optional rooms.yaml;
//   - TUM RGB-D folder: rgb.txt (same line form); calibration from --calib, else a
//     camera.yaml in the folder, else the published one of the Freiburg camera the
//     folder's name says (freiburg1/2/3);
//   - EuRoC MAV folder (the folder holding cam0/, or mav0/ above it): cam0/data.csv
//     ("timestamp_ns,filename", images under cam0/data/), calibration from
//     cam0/sensor.yaml (pinhole, radial-tangential) unless --calib is given.
// Never groundtruth.txt, gt_map.yaml or lidar.pcd: those are for the evaluation only.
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
  int line = 0;         // line of the image list, for messages
};

enum class FolderLayout { kMhslam, kTum, kEuroc };
const char* FolderLayoutName(FolderLayout layout);
// The layout of `folder` by the files it holds; nullopt when it is none of them.
std::optional<FolderLayout> DetectFolderLayout(const std::string& folder);

struct FolderOverrides {
  std::string calibration;  // camera.yaml (OpenCV FileStorage) to use instead of the folder's
  std::string rooms;        // rooms.yaml to use instead of the folder's
};

class Sequence {
 public:
  // Throws InputError (naming the file and line) on a missing or malformed
  // calibration / image list / rooms.yaml, unsorted stamps or an empty list.
  explicit Sequence(const std::string& folder, const FolderOverrides& overrides = {});
  Sequence(const std::string& folder, FolderLayout layout, const FolderOverrides& overrides = {});

  const std::string& folder() const { return folder_; }
  FolderLayout layout() const { return layout_; }
  const std::string& list_path() const { return list_; }
  const CameraCalibration& calibration() const { return calibration_; }
  const std::optional<RoomDictionary>& rooms() const { return rooms_; }
  size_t size() const { return frames_.size(); }
  const FrameRef& frame(size_t i) const { return frames_[i]; }

  // The frame as 8-bit grey; nullopt (with `warning` set) when it cannot be read or
  // does not match the calibration's image size: the run skips and counts it.
  std::optional<cv::Mat> LoadGrey(size_t i, std::string* warning = nullptr) const;

 private:
  void ReadList(char separator, double stamp_unit);

  std::string folder_, list_;
  FolderLayout layout_ = FolderLayout::kMhslam;
  CameraCalibration calibration_;
  std::optional<RoomDictionary> rooms_;
  std::vector<FrameRef> frames_;
};

// 8-bit grey of a decoded frame (grey, BGR, BGRA; 8 or 16 bits) with one colour
// conversion (cv::cvtColor's) for every input kind, so a folder, a bag and a video of
// the same pixels give the same grey; empty for anything else.
cv::Mat ToGrey8(const cv::Mat& image);

// The published calibrations of the TUM RGB-D Freiburg 1/2/3 colour cameras (640x480,
// 30 Hz); nullopt for another number.
std::optional<CameraCalibration> TumFreiburgCalibration(int camera);

// An EuRoC cam0/sensor.yaml (pinhole, radial-tangential) as a calibration.
CameraCalibration ReadEurocSensorYaml(const std::string& path);

}  // namespace mhslam::slam
