// The one slam file that includes the ROS headers.
#include "slam/bag_source.h"

#include <algorithm>
#include <map>
#include <optional>

#include <boost/make_shared.hpp>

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
#include "slam/bag_records.h"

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

// The messages of a bag, one topic or all, through rosbag_storage when the bag is
// whole (in time order, from its index) and through the record reader when the library
// cannot open it: cut short, corrupt after some record, never indexed (file order,
// every intact chunk). The record walk runs first in every case: rosbag allocates what
// a corrupt length says (fuzzing found a 4 GB header length that exhausted memory
// inside the library). Bags of other versions are left to rosbag.
class Messages {
 public:
  Messages(const std::string& path, std::optional<std::string> topic) : path_(path), topic_(std::move(topic)) {
    const BagScan scan = ScanBagRecords(path);
    if (scan.v2 && !scan.Intact()) {
      damage_ = scan.problem;
      records_ = std::make_unique<BagRecordReader>(path);
      return;
    }
    try {
      bag_.open(path, rosbag::bagmode::Read);
      view_ = topic_ ? std::make_unique<rosbag::View>(bag_, rosbag::TopicQuery(*topic_)) : std::make_unique<rosbag::View>(bag_);
    } catch (const std::exception& e) {
      throw InputError(path, 0, std::string("cannot read the bag: ") + e.what());
    }
  }

  bool damaged() const { return records_ != nullptr; }
  // The number of messages: the index's count; a damaged bag's by a first pass.
  size_t Count() const {
    if (view_) return view_->size();
    size_t n = 0;
    BagRecordReader pass(path_);
    for (BagRecordMessage m; pass.Next(&m);) n += !topic_ || m.topic == *topic_;
    return n;
  }
  // The connections of an intact bag, in index order (a damaged bag's come with its messages).
  std::vector<std::pair<std::string, std::string>> Topics() const {
    std::vector<std::pair<std::string, std::string>> topics;
    if (view_) for (const rosbag::ConnectionInfo* c : view_->getConnections()) topics.emplace_back(c->topic, c->datatype);
    return topics;
  }

  bool Next() {
    if (records_) {
      while (records_->Next(&raw_)) {
        if (!topic_ || raw_.topic == *topic_) return true;
      }
      return false;
    }
    try {
      if (!started_) it_ = view_->begin();
      else ++it_;
      started_ = true;
    } catch (const std::exception& e) {  // a corrupt chunk the index pointed at
      error_ = e.what();
      return false;
    }
    return it_ != view_->end();
  }
  const std::string& topic() const { return records_ ? raw_.topic : it_->getTopic(); }
  const std::string& type() const { return records_ ? raw_.type : it_->getDataType(); }
  double time() const { return records_ ? raw_.time : it_->getTime().toSec(); }
  // The message as T; null when it holds another type. Throws when it is malformed.
  template <class T>
  boost::shared_ptr<T> As() {
    if (!records_) return it_->instantiate<T>();
    if (raw_.type != ros::message_traits::datatype<T>()) return nullptr;
    auto m = boost::make_shared<T>();
    // (IStream takes a mutable pointer; deserialising only reads)
    ros::serialization::IStream stream(reinterpret_cast<uint8_t*>(const_cast<char*>(raw_.data.data())),
                                       static_cast<uint32_t>(raw_.data.size()));
    ros::serialization::deserialize(stream, *m);
    return m;
  }
  // Non-empty when the bag is damaged or reading stopped early: where and why.
  std::string Stopped(size_t read) const {
    if (records_) {
      return path_ + ": damaged (" + damage_ + "); " +
             (records_->stopped().empty() ? "read its " + std::to_string(records_->messages()) + " messages, " +
                                                std::to_string(records_->chunks()) + " chunks, in file order"
                                          : "stopped at " + records_->stopped());
    }
    return error_.empty() ? std::string() : path_ + ": stopped after " + std::to_string(read) + " messages (" + error_ + ")";
  }

 private:
  std::string path_;
  std::optional<std::string> topic_;
  rosbag::Bag bag_;
  std::unique_ptr<rosbag::View> view_;
  rosbag::View::iterator it_;
  bool started_ = false;
  std::string error_;
  std::unique_ptr<BagRecordReader> records_;
  std::string damage_;
  BagRecordMessage raw_;
};

}  // namespace

BagInfo ReadBagInfo(const std::string& path) {
  BagInfo info;
  try {
    Messages messages(path, std::nullopt);
    std::map<std::string, size_t> index;
    const auto topic_of = [&](const std::string& name, const std::string& type) -> BagTopic& {
      const auto [it, added] = index.emplace(name, info.topics.size());
      if (added) info.topics.push_back({name, type, 0, 0.0, 0.0});
      return info.topics[it->second];
    };
    for (const auto& [name, type] : messages.Topics()) topic_of(name, type);
    size_t read = 0;
    while (messages.Next()) {
      ++read;
      BagTopic& t = topic_of(messages.topic(), messages.type());
      const double s = messages.time();
      if (t.count == 0) t.first_s = s;
      t.last_s = std::max(t.last_s, s);
      ++t.count;
      if (!info.calibration && messages.type() == "sensor_msgs/CameraInfo") {
        if (auto ci = messages.As<sensor_msgs::CameraInfo>()) {
          info.camera_info_topic = messages.topic();
          info.calibration = FromCameraInfo(*ci);
          info.distortion_model = ci->distortion_model;
        }
      }
    }
    info.stopped = messages.Stopped(read);
    if (messages.damaged() && read == 0) throw InputError(path, 0, "no intact message in the bag: " + info.stopped);
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(path, 0, std::string("cannot read the bag: ") + e.what());
  }
  return info;
}

BagCameraInfo ReadBagCameraInfo(const std::string& path, const std::string& topic) {
  try {
    Messages messages(path, topic);
    if (messages.Next()) {
      auto ci = messages.As<sensor_msgs::CameraInfo>();
      if (!ci) throw InputError(path, 0, "topic '" + topic + "' holds " + messages.type() + ", expected sensor_msgs/CameraInfo");
      return {FromCameraInfo(*ci), ci->distortion_model};
    }
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(path, 0, std::string("cannot read the bag: ") + e.what());
  }
  throw InputError(path, 0, "no messages on the camera info topic '" + topic + "'");
}

Trajectory ReadBagPoses(const std::string& path, const std::string& topic, std::string* warning) {
  Trajectory traj;
  size_t read = 0;
  try {
    Messages messages(path, topic);
    for (; messages.Next(); ++read) {
      const geometry_msgs::Pose* pose = nullptr;
      double stamp = 0.0;
      geometry_msgs::PoseStamped::ConstPtr ps;
      geometry_msgs::PoseWithCovarianceStamped::ConstPtr pc;
      nav_msgs::Odometry::ConstPtr od;
      if ((ps = messages.As<geometry_msgs::PoseStamped>())) {
        pose = &ps->pose;
        stamp = ps->header.stamp.toSec();
      } else if ((pc = messages.As<geometry_msgs::PoseWithCovarianceStamped>())) {
        pose = &pc->pose.pose;
        stamp = pc->header.stamp.toSec();
      } else if ((od = messages.As<nav_msgs::Odometry>())) {
        pose = &od->pose.pose;
        stamp = od->header.stamp.toSec();
      } else {
        throw InputError(path, 0, "topic '" + topic + "' holds " + messages.type() +
                                      ", expected geometry_msgs/PoseStamped, PoseWithCovarianceStamped or nav_msgs/Odometry");
      }
      if (traj.has_stamps() && !(stamp > traj.stamps.back())) continue;  // repeated or out of order
      const auto& o = pose->orientation;
      traj.Append(stamp, PoseFromPositionQuatXYZW(Eigen::Vector3d(pose->position.x, pose->position.y, pose->position.z),
                                                  o.x, o.y, o.z, o.w));
    }
    if (warning) *warning = messages.Stopped(read);
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(path, 0, std::string("cannot read the bag: ") + e.what());
  }
  if (read == 0) throw InputError(path, 0, "no messages on the pose topic '" + topic + "'");
  return traj;
}

struct BagImageSource::Impl {
  std::string path, topic;
  std::unique_ptr<Messages> messages;
  size_t size = 0, read = 0;
  bool ended = false;
  std::string stopped;
};

BagImageSource::BagImageSource(const std::string& path, const std::string& topic) : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  impl_->topic = topic;
  try {
    impl_->messages = std::make_unique<Messages>(path, topic);
    impl_->size = impl_->messages->Count();
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(path, 0, std::string("cannot read the bag: ") + e.what());
  }
  if (impl_->size == 0) {
    const std::string damage = impl_->messages->damaged() ? " (" + impl_->messages->Stopped(0) + ")" : "";
    throw InputError(path, 0, "no messages on the image topic '" + topic + "'" + damage);
  }
}

BagImageSource::~BagImageSource() = default;

size_t BagImageSource::size() const { return impl_->size; }

std::optional<BagFrame> BagImageSource::Next(std::string* warning) {
  if (impl_->ended) return std::nullopt;
  Messages& m = *impl_->messages;
  if (!m.Next()) {
    impl_->ended = true;
    impl_->stopped = m.Stopped(impl_->read);
    return std::nullopt;
  }
  std::string why;
  BagFrame frame;
  try {
    if (auto img = m.As<sensor_msgs::Image>()) {
      frame.stamp = img->header.stamp.toSec();
      frame.grey = GreyFromImage(*img, &why);
    } else if (auto c = m.As<sensor_msgs::CompressedImage>()) {
      frame.stamp = c->header.stamp.toSec();
      frame.grey = cv::imdecode(c->data, cv::IMREAD_GRAYSCALE);
      if (frame.grey.empty()) why = "cannot decode the compressed image (format '" + c->format + "')";
    } else {
      why = "message type " + m.type() + " is not sensor_msgs/Image or CompressedImage";
    }
  } catch (const std::exception& e) {
    frame.grey.release();
    why = e.what();
  }
  if (frame.stamp <= 0.0) frame.stamp = m.time();  // header without stamp: bag time
  if (frame.grey.empty() && warning) {
    *warning = impl_->path + ": " + impl_->topic + " at " + std::to_string(m.time()) + " s: " + why + ", skipped";
  }
  ++impl_->read;
  return frame;
}

const std::string& BagImageSource::stopped() const { return impl_->stopped; }

}  // namespace mhslam::slam
