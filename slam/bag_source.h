// ROS1 bags in (Debian's rosbag_storage, no ROS install): what a bag holds, its camera
// calibration from sensor_msgs/CameraInfo, and its frames from sensor_msgs/Image
// (rgb8, bgr8, mono8, yuv422/yuyv, uyvy) or sensor_msgs/CompressedImage (JPEG, PNG), as
// 8-bit grey with the header stamps.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/calibration.h"
#include "core/trajectory.h"

namespace mhslam::slam {

struct BagTopic {
  std::string name, type;
  size_t count = 0;
  double first_s = 0.0, last_s = 0.0;  // bag times, seconds
  double RateHz() const { return count > 1 && last_s > first_s ? (count - 1) / (last_s - first_s) : 0.0; }
};

struct BagInfo {
  std::vector<BagTopic> topics;
  std::optional<std::string> camera_info_topic;
  std::optional<CameraCalibration> calibration;  // from the first CameraInfo
  std::string distortion_model;                  // as the CameraInfo says
  // Non-empty for a damaged bag (cut short, corrupt, never indexed) read chunk by chunk:
  // where and why it stopped, what was read.
  std::string stopped;
};

// A damaged bag — cut short, corrupt after some record, never indexed — is read chunk
// by chunk up to the damage (every intact message, in file order) and says so in
// `stopped`. Throws InputError naming the bag when it cannot be opened or has no intact
// message.
BagInfo ReadBagInfo(const std::string& path);

struct BagCameraInfo {
  CameraCalibration calibration;
  std::string distortion_model;
};
// The first sensor_msgs/CameraInfo on `topic`; InputError when there is none.
BagCameraInfo ReadBagCameraInfo(const std::string& path, const std::string& topic);

// The poses of a geometry_msgs/PoseStamped, PoseWithCovarianceStamped or
// nav_msgs/Odometry topic as a trajectory (header stamps; a repeated stamp keeps the
// first pose). Throws InputError when the topic is absent or holds another type.
// `warning` gets where a damaged bag stopped.
Trajectory ReadBagPoses(const std::string& path, const std::string& topic, std::string* warning = nullptr);

struct BagFrame {
  double stamp = 0.0;  // header.stamp, seconds
  cv::Mat grey;        // CV_8UC1
};

// The frames of one image topic, in bag order.
class BagImageSource {
 public:
  BagImageSource(const std::string& path, const std::string& topic);
  ~BagImageSource();
  BagImageSource(const BagImageSource&) = delete;
  BagImageSource& operator=(const BagImageSource&) = delete;

  size_t size() const;
  // Decodes the next frame; nullopt at the end. A frame that cannot be decoded comes
  // back with an empty image and the reason in `warning` (the run skips and counts it).
  std::optional<BagFrame> Next(std::string* warning = nullptr);
  // After the last frame: non-empty when the bag is damaged or reading stopped early at
  // a corrupt chunk: where and why.
  const std::string& stopped() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mhslam::slam
