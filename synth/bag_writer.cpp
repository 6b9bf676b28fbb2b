// The one synth file that includes the ROS headers.
#include "synth/bag_writer.h"

#include <geometry_msgs/PoseStamped.h>
#include <rosbag/bag.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>

#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace mhslam::synth {

struct BagWriter::Impl {
  rosbag::Bag bag;
  std::string path;
  sensor_msgs::CameraInfo info;
  uint32_t seq = 0;
  bool open = false;
};

BagWriter::BagWriter(const std::string& path, const CameraCalibration& k, const std::string& compression)
    : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  rosbag::CompressionType type = rosbag::compression::Uncompressed;
  if (compression == "bz2") type = rosbag::compression::BZ2;
  else if (compression == "lz4") type = rosbag::compression::LZ4;
  else if (compression != "none") throw InputError("bag compression '" + compression + "': expected none, bz2 or lz4");
  try {
    impl_->bag.open(path, rosbag::bagmode::Write);
    impl_->bag.setCompression(type);
  } catch (const rosbag::BagException& e) {
    throw InputError(path, 0, std::string("cannot create the bag: ") + e.what());
  }
  impl_->open = true;
  sensor_msgs::CameraInfo& info = impl_->info;
  info.header.frame_id = "camera_color_optical_frame";
  info.width = static_cast<uint32_t>(k.image_width);
  info.height = static_cast<uint32_t>(k.image_height);
  info.distortion_model = "plumb_bob";
  info.D.assign(k.distortion.begin(), k.distortion.end());
  info.K = {k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0};
  info.R = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
  info.P = {k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0};
}

BagWriter::~BagWriter() {
  try {
    Close();
  } catch (...) {
  }
}

void BagWriter::Write(double stamp, const cv::Mat& image, const Pose3& T_w_c) {
  MHSLAM_CHECK(impl_->open, "bag closed");
  MHSLAM_CHECK(stamp > 0.0, "bag stamps must be positive");
  const ros::Time time(stamp);
  sensor_msgs::Image msg;
  msg.header.seq = impl_->seq;
  msg.header.stamp = time;
  msg.header.frame_id = impl_->info.header.frame_id;
  msg.height = static_cast<uint32_t>(image.rows);
  msg.width = static_cast<uint32_t>(image.cols);
  msg.is_bigendian = 0;
  cv::Mat data;
  if (image.channels() == 3) {
    cv::cvtColor(image, data, cv::COLOR_BGR2RGB);
    msg.encoding = "rgb8";
  } else {
    data = image;
    msg.encoding = "mono8";
  }
  msg.step = static_cast<uint32_t>(data.cols * data.channels());
  msg.data.resize(static_cast<size_t>(msg.step) * data.rows);
  for (int r = 0; r < data.rows; ++r) std::memcpy(&msg.data[static_cast<size_t>(r) * msg.step], data.ptr(r), msg.step);
  sensor_msgs::CameraInfo info = impl_->info;
  info.header.seq = impl_->seq;
  info.header.stamp = time;
  geometry_msgs::PoseStamped pose;
  pose.header.seq = impl_->seq;
  pose.header.stamp = time;
  pose.header.frame_id = "world";
  const Eigen::Quaterniond q(T_w_c.linear());
  pose.pose.position.x = T_w_c.translation().x();
  pose.pose.position.y = T_w_c.translation().y();
  pose.pose.position.z = T_w_c.translation().z();
  pose.pose.orientation.x = q.x();
  pose.pose.orientation.y = q.y();
  pose.pose.orientation.z = q.z();
  pose.pose.orientation.w = q.w();
  try {
    impl_->bag.write("/camera/color/image_raw", time, msg);
    impl_->bag.write("/camera/color/camera_info", time, info);
    impl_->bag.write("/ground_truth/pose", time, pose);
  } catch (const rosbag::BagException& e) {
    throw InputError(impl_->path, 0, std::string("cannot write to the bag: ") + e.what());
  }
  ++impl_->seq;
}

void BagWriter::Close() {
  if (!impl_->open) return;
  impl_->open = false;
  impl_->bag.close();
}

}  // namespace mhslam::synth
