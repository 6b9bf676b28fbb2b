// The one slam file that includes the ROS headers.
#include "slam/bag_source.h"

#include <cstring>
#include <fstream>
#include <map>
#include <optional>

#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/PoseWithCovarianceStamped.h>
#include <nav_msgs/Odometry.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace mhslam::slam {
namespace {

CameraCalibration FromCameraInfo(const sensor_msgs::CameraInfo& info) {
  CameraCalibration k;
  k.image_width = static_cast<int>(info.width);
  k.image_height = static_cast<int>(info.height);
  k.fx = info.K[0];
  k.cx = info.K[2];
  k.fy = info.K[4];
  k.cy = info.K[5];
  const bool fisheye = info.distortion_model == "equidistant";
  if (fisheye) k.distortion_model = DistortionModel::kEquidistant;
  for (size_t i = 0; i < (fisheye ? 4u : 5u) && i < info.D.size(); ++i) k.distortion[i] = info.D[i];
  return k;
}

// 8-bit grey from a raw sensor_msgs/Image; empty on an unsupported or short buffer.
cv::Mat GreyFromImage(const sensor_msgs::Image& m, std::string* why) {
  const int w = static_cast<int>(m.width), h = static_cast<int>(m.height);
  int channels = 0, code = -1;
  if (m.encoding == "mono8") channels = 1;
  else if (m.encoding == "rgb8") channels = 3, code = cv::COLOR_RGB2GRAY;
  else if (m.encoding == "bgr8") channels = 3, code = cv::COLOR_BGR2GRAY;
  else if (m.encoding == "rgba8") channels = 4, code = cv::COLOR_RGBA2GRAY;
  else if (m.encoding == "bgra8") channels = 4, code = cv::COLOR_BGRA2GRAY;
  else if (m.encoding == "yuv422" || m.encoding == "uyvy") channels = 2, code = cv::COLOR_YUV2GRAY_UYVY;
  else if (m.encoding == "yuyv" || m.encoding == "yuv422_yuy2") channels = 2, code = cv::COLOR_YUV2GRAY_YUYV;
  else {
    *why = "unsupported encoding '" + m.encoding + "' (mono8, rgb8, bgr8, rgba8, bgra8, yuv422/uyvy, yuyv)";
    return {};
  }
  if (w <= 0 || h <= 0 || m.step < static_cast<uint32_t>(w * channels) ||
      m.data.size() < static_cast<size_t>(m.step) * h) {
    *why = "image buffer is shorter than width x height x channels";
    return {};
  }
  const cv::Mat view(h, w, CV_8UC(channels), const_cast<uint8_t*>(m.data.data()), m.step);
  cv::Mat grey;
  if (code < 0) grey = view.clone(); else cv::cvtColor(view, grey, code);
  return grey;
}

// The record structure of a ROS bag v2.0, walked before rosbag_storage opens it: every
// top-level record (op, header, data) must fit in the file, and the sizes rosbag will
// allocate from (a chunk's uncompressed size, a header's length) must be sane — else
// rosbag allocates what a corrupt length says (fuzzing found a 4 GB header length that
// exhausted memory inside the library). Bags of other versions are left to rosbag.
void CheckBagRecords(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "cannot open the bag");
  in.seekg(0, std::ios::end);
  const uint64_t size = static_cast<uint64_t>(in.tellg());
  in.seekg(0);
  char magic[13] = {0};
  in.read(magic, 13);
  if (!in || std::string(magic, 13) != "#ROSBAG V2.0\n") return;
  auto u32 = [&](uint64_t at, const char* what) {
    uint32_t v = 0;
    if (!in.read(reinterpret_cast<char*>(&v), 4)) {
      throw InputError(path, 0, std::string("cut short in a record's ") + what + " at byte " + std::to_string(at) +
                                    " (a bag written to the end has its index there)");
    }
    return v;
  };
  constexpr uint32_t kMaxHeader = 16u << 20;         // bytes; real headers are a few KB
  constexpr uint64_t kMaxChunk = uint64_t{1} << 30;  // uncompressed chunk bytes
  uint64_t pos = 13;
  size_t records = 0;
  while (pos < size) {
    const uint32_t header_len = u32(pos, "header length");
    if (header_len > kMaxHeader || pos + 4 + header_len + 4 > size) {
      throw InputError(path, 0, "record " + std::to_string(records) + " at byte " + std::to_string(pos) + " claims a " +
                                    std::to_string(header_len) + "-byte header, the file has " +
                                    std::to_string(size - pos) + " bytes left: corrupt or cut short");
    }
    std::string header(header_len, '\0');
    in.read(header.data(), header_len);
    // fields: uint32 length, then name=value
    int op = -1;
    std::string compression;
    std::optional<uint64_t> chunk_size, index_pos;
    for (size_t f = 0; f + 4 <= header.size();) {
      uint32_t len = 0;
      std::memcpy(&len, header.data() + f, 4);
      if (len > header.size() - f - 4) {
        throw InputError(path, 0, "record " + std::to_string(records) + " at byte " + std::to_string(pos) +
                                      ": a header field runs past its header: corrupt");
      }
      const std::string field = header.substr(f + 4, len);
      const size_t eq = field.find('=');
      if (eq != std::string::npos) {
        const std::string name = field.substr(0, eq), value = field.substr(eq + 1);
        if (name == "op" && value.size() == 1) op = static_cast<unsigned char>(value[0]);
        if (name == "compression") compression = value;
        if (name == "size" && value.size() == 4) {
          uint32_t v;
          std::memcpy(&v, value.data(), 4);
          chunk_size = v;
        }
        if (name == "index_pos" && value.size() == 8) {
          uint64_t v;
          std::memcpy(&v, value.data(), 8);
          index_pos = v;
        }
      }
      f += 4 + len;
    }
    const uint64_t data_at = pos + 4 + header_len;
    const uint32_t data_len = u32(data_at, "data length");
    if (data_at + 4 + data_len > size) {
      throw InputError(path, 0, "record " + std::to_string(records) + " at byte " + std::to_string(pos) + " claims " +
                                    std::to_string(data_len) + " bytes of data, the file has " +
                                    std::to_string(size - data_at - 4) + " left: corrupt or cut short");
    }
    if (op == 0x03 && index_pos && *index_pos > size) {
      throw InputError(path, 0, "the bag header puts its index at byte " + std::to_string(*index_pos) +
                                    ", past the end of the " + std::to_string(size) + "-byte file: cut short or corrupt");
    }
    if (op == 0x05 && chunk_size &&
        (*chunk_size > kMaxChunk || (compression == "none" && *chunk_size != data_len))) {
      throw InputError(path, 0, "chunk at byte " + std::to_string(pos) + " claims " + std::to_string(*chunk_size) +
                                    " bytes uncompressed (" + (compression.empty() ? "?" : compression) + ", " +
                                    std::to_string(data_len) + " stored): corrupt");
    }
    pos = data_at + 4 + data_len;
    in.seekg(static_cast<std::streamoff>(pos));
    ++records;
  }
}

}  // namespace

BagInfo ReadBagInfo(const std::string& path) {
  BagInfo info;
  CheckBagRecords(path);
  try {
    rosbag::Bag bag(path, rosbag::bagmode::Read);
    rosbag::View view(bag);
    std::map<std::string, size_t> index;
    for (const rosbag::ConnectionInfo* c : view.getConnections()) {
      if (index.count(c->topic)) continue;
      index[c->topic] = info.topics.size();
      info.topics.push_back({c->topic, c->datatype, 0, 0.0, 0.0});
    }
    for (const rosbag::MessageInstance& m : view) {
      BagTopic& t = info.topics[index[m.getTopic()]];
      const double s = m.getTime().toSec();
      if (t.count == 0) t.first_s = s;
      t.last_s = s;
      ++t.count;
      if (!info.calibration && m.getDataType() == "sensor_msgs/CameraInfo") {
        if (auto ci = m.instantiate<sensor_msgs::CameraInfo>()) {
          info.camera_info_topic = m.getTopic();
          info.calibration = FromCameraInfo(*ci);
          info.distortion_model = ci->distortion_model;
        }
      }
    }
  } catch (const rosbag::BagException& e) {
    throw InputError(path, 0, std::string("cannot read the bag: ") + e.what());
  } catch (const std::exception& e) {
    throw InputError(path, 0, std::string("cannot read the bag: ") + e.what());
  }
  return info;
}

BagCameraInfo ReadBagCameraInfo(const std::string& path, const std::string& topic) {
  CheckBagRecords(path);
  try {
    rosbag::Bag bag(path, rosbag::bagmode::Read);
    rosbag::View view(bag, rosbag::TopicQuery(topic));
    for (const rosbag::MessageInstance& m : view) {
      auto ci = m.instantiate<sensor_msgs::CameraInfo>();
      if (!ci) throw InputError(path, 0, "topic '" + topic + "' holds " + m.getDataType() + ", expected sensor_msgs/CameraInfo");
      return {FromCameraInfo(*ci), ci->distortion_model};
    }
  } catch (const rosbag::BagException& e) {
    throw InputError(path, 0, std::string("cannot read the bag: ") + e.what());
  }
  throw InputError(path, 0, "no messages on the camera info topic '" + topic + "'");
}

Trajectory ReadBagPoses(const std::string& path, const std::string& topic) {
  Trajectory traj;
  size_t messages = 0;
  CheckBagRecords(path);
  try {
    rosbag::Bag bag(path, rosbag::bagmode::Read);
    rosbag::View view(bag, rosbag::TopicQuery(topic));
    for (const rosbag::MessageInstance& m : view) {
      ++messages;
      const geometry_msgs::Pose* pose = nullptr;
      double stamp = 0.0;
      geometry_msgs::PoseStamped::ConstPtr ps;
      geometry_msgs::PoseWithCovarianceStamped::ConstPtr pc;
      nav_msgs::Odometry::ConstPtr od;
      if ((ps = m.instantiate<geometry_msgs::PoseStamped>())) {
        pose = &ps->pose;
        stamp = ps->header.stamp.toSec();
      } else if ((pc = m.instantiate<geometry_msgs::PoseWithCovarianceStamped>())) {
        pose = &pc->pose.pose;
        stamp = pc->header.stamp.toSec();
      } else if ((od = m.instantiate<nav_msgs::Odometry>())) {
        pose = &od->pose.pose;
        stamp = od->header.stamp.toSec();
      } else {
        throw InputError(path, 0, "topic '" + topic + "' holds " + m.getDataType() +
                                      ", expected geometry_msgs/PoseStamped, PoseWithCovarianceStamped or nav_msgs/Odometry");
      }
      if (traj.has_stamps() && !(stamp > traj.stamps.back())) continue;  // repeated or out of order
      const auto& o = pose->orientation;
      traj.Append(stamp, PoseFromPositionQuatXYZW(Eigen::Vector3d(pose->position.x, pose->position.y, pose->position.z),
                                                  o.x, o.y, o.z, o.w));
    }
  } catch (const rosbag::BagException& e) {
    throw InputError(path, 0, std::string("cannot read the bag: ") + e.what());
  }
  if (messages == 0) throw InputError(path, 0, "no messages on the pose topic '" + topic + "'");
  return traj;
}

struct BagImageSource::Impl {
  std::string path, topic;
  rosbag::Bag bag;
  std::unique_ptr<rosbag::View> view;
  rosbag::View::iterator it;
  size_t size = 0, read = 0;
  std::string stopped;
};

BagImageSource::BagImageSource(const std::string& path, const std::string& topic) : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  impl_->topic = topic;
  CheckBagRecords(path);
  try {
    impl_->bag.open(path, rosbag::bagmode::Read);
    impl_->view = std::make_unique<rosbag::View>(impl_->bag, rosbag::TopicQuery(topic));
  } catch (const std::exception& e) {
    throw InputError(path, 0, std::string("cannot read the bag: ") + e.what());
  }
  impl_->size = impl_->view->size();
  if (impl_->size == 0) throw InputError(path, 0, "no messages on the image topic '" + topic + "'");
  impl_->it = impl_->view->begin();
}

BagImageSource::~BagImageSource() = default;

size_t BagImageSource::size() const { return impl_->size; }

std::optional<BagFrame> BagImageSource::Next(std::string* warning) {
  if (impl_->it == impl_->view->end()) return std::nullopt;
  // the iterator owns the message: read it before advancing
  const rosbag::MessageInstance& m = *impl_->it;
  std::string why;
  BagFrame frame;
  try {
    if (auto img = m.instantiate<sensor_msgs::Image>()) {
      frame.stamp = img->header.stamp.toSec();
      frame.grey = GreyFromImage(*img, &why);
    } else if (auto c = m.instantiate<sensor_msgs::CompressedImage>()) {
      frame.stamp = c->header.stamp.toSec();
      frame.grey = cv::imdecode(c->data, cv::IMREAD_GRAYSCALE);
      if (frame.grey.empty()) why = "cannot decode the compressed image (format '" + c->format + "')";
    } else {
      why = "message type " + m.getDataType() + " is not sensor_msgs/Image or CompressedImage";
    }
  } catch (const std::exception& e) {
    frame.grey.release();
    why = e.what();
  }
  if (frame.stamp <= 0.0) frame.stamp = m.getTime().toSec();  // header without stamp: bag time
  if (frame.grey.empty() && warning) {
    *warning = impl_->path + ": " + impl_->topic + " at " + std::to_string(m.getTime().toSec()) + " s: " + why + ", skipped";
  }
  ++impl_->read;
  try {
    ++impl_->it;
  } catch (const std::exception& e) {  // a truncated or corrupt chunk: keep what was read
    impl_->stopped = impl_->path + ": stopped after " + std::to_string(impl_->read) + " of " +
                     std::to_string(impl_->size) + " messages on " + impl_->topic + " (" + e.what() + ")";
    impl_->it = impl_->view->end();
  }
  return frame;
}

const std::string& BagImageSource::stopped() const { return impl_->stopped; }

}  // namespace mhslam::slam
