// What `mhslam run` reads: a recording as frames in order, with its calibration and,
// when it came with one, its room dictionary. One interface for every input kind:
//   - an image folder (slam/sequence.h: mhslam sequence folder, TUM RGB-D, EuRoC);
//   - a ROS1 bag (.bag): sensor_msgs/Image or CompressedImage on the image topic,
//     calibration from its sensor_msgs/CameraInfo unless --calib is given;
//   - a video file (anything OpenCV's VideoCapture opens): stamps from the container,
//     or frame index / --fps; calibration from --calib (or camera.yaml beside it).
#pragma once

#include <memory>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "core/calibration.h"
#include "slam/room_dictionary.h"

namespace mhslam::slam {

struct InputFrame {
  double stamp = 0.0;
  cv::Mat grey;  // empty: the frame could not be read (skipped, counted)
  std::string warning;
};

// A recording, read in order.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual size_t size() const = 0;                // frames announced (0: unknown)
  virtual bool Next(InputFrame* frame) = 0;       // false at the end
  virtual const CameraCalibration& calibration() const = 0;
  // The room dictionary that came with the recording (rooms.yaml, --rooms), if any.
  virtual const std::optional<RoomDictionary>& rooms() const = 0;
  virtual std::string name() const = 0;   // the path, for messages
  virtual std::string kind() const = 0;   // "mhslam sequence folder", "ROS1 bag", ...
  // Why the source ended before its announced size (a truncated bag or video), if so.
  virtual std::string stopped() const { return {}; }
};

struct InputOptions {
  std::string calibration;  // camera.yaml (OpenCV FileStorage) instead of the input's own
  std::string rooms;        // rooms.yaml instead of the input's own
  std::string image_topic;  // bags: default the only image topic
  std::string info_topic;   // bags: default the first CameraInfo topic
  double fps = 0.0;         // videos: stamps = index / fps instead of the container's
};

// Opens a folder, bag or video by what `path` is. Throws InputError naming the path
// and what was expected: an unknown kind, a missing topic (listing those present),
// a calibration that does not match the frames' size, ...
std::unique_ptr<FrameSource> OpenInput(const std::string& path, const InputOptions& options = {});

// A sequence folder (camera.yaml, images.txt, optional rooms.yaml).
std::unique_ptr<FrameSource> OpenSequenceFolder(const std::string& folder);

}  // namespace mhslam::slam
