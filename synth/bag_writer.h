// The rendered frames as a ROS1 bag (Debian's rosbag_storage, no ROS install), as a
// D435 driver records them: sensor_msgs/Image (rgb8 or mono8) on
// /camera/color/image_raw, sensor_msgs/CameraInfo (plumb_bob) on
// /camera/color/camera_info, and the ground truth as geometry_msgs/PoseStamped
// (T_w_c, frame "world") on /ground_truth/pose. Header stamps are the frames' stamps.
#pragma once

#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "core/calibration.h"
#include "core/pose.h"

namespace mhslam::synth {

class BagWriter {
 public:
  // `compression`: "none", "bz2" or "lz4" (the chunks', as `rosbag record --bz2|--lz4`).
  BagWriter(const std::string& path, const CameraCalibration& calibration, const std::string& compression = "none");
  ~BagWriter();
  BagWriter(const BagWriter&) = delete;
  BagWriter& operator=(const BagWriter&) = delete;

  // `image` is BGR (CV_8UC3) or grey (CV_8UC1); `stamp` in seconds (> 0).
  void Write(double stamp, const cv::Mat& image, const Pose3& T_w_c);
  void Close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mhslam::synth
