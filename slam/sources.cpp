#include "slam/sources.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "slam/bag_source.h"
#include "slam/sequence.h"

namespace mhslam::slam {
namespace fs = std::filesystem;
namespace {

std::string SizeText(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

// A calibration for another image size is an error before any work.
void CheckFirstFrame(const std::string& name, const cv::Mat& grey, const CameraCalibration& c,
                     const std::string& calib_source) {
  if (grey.empty() || (grey.cols == c.image_width && grey.rows == c.image_height)) return;
  throw InputError(name, 0,
                   "the frames are " + SizeText(grey.cols, grey.rows) + " pixels but the calibration (" + calib_source +
                       ") says " + SizeText(c.image_width, c.image_height));
}

std::optional<RoomDictionary> RoomsOption(const InputOptions& o) {
  if (o.rooms.empty()) return std::nullopt;
  return ReadRoomDictionary(o.rooms);
}

class FolderSource : public FrameSource {
 public:
  FolderSource(const std::string& folder, const InputOptions& o) : seq_(folder, FolderOverrides{o.calibration, o.rooms}) {
    // The first readable frame's size against the calibration (an error before any work).
    for (size_t i = 0; i < seq_.size(); ++i) {
      const cv::Mat first = cv::imread(seq_.frame(i).path, cv::IMREAD_UNCHANGED);
      if (first.empty()) continue;
      CheckFirstFrame(seq_.frame(i).path, first, seq_.calibration(), o.calibration.empty() ? "the folder's" : o.calibration);
      break;
    }
  }
  size_t size() const override { return seq_.size(); }
  bool Next(InputFrame* f) override {
    if (next_ >= seq_.size()) return false;
    f->stamp = seq_.frame(next_).stamp;
    f->warning.clear();
    auto grey = seq_.LoadGrey(next_, &f->warning);
    f->grey = grey ? *grey : cv::Mat();
    ++next_;
    return true;
  }
  const CameraCalibration& calibration() const override { return seq_.calibration(); }
  const std::optional<RoomDictionary>& rooms() const override { return seq_.rooms(); }
  std::string name() const override { return seq_.folder(); }
  std::string kind() const override { return FolderLayoutName(seq_.layout()); }

 private:
  Sequence seq_;
  size_t next_ = 0;
};

class BagSource : public FrameSource {
 public:
  BagSource(const std::string& path, const InputOptions& o) : path_(path), rooms_(RoomsOption(o)) {
    const BagInfo info = ReadBagInfo(path);
    std::string topics;
    for (const BagTopic& t : info.topics) topics += "\n  " + t.name + " (" + t.type + ", " + std::to_string(t.count) + ")";
    std::string topic = o.image_topic;
    if (topic.empty()) {
      std::vector<std::string> images;
      for (const BagTopic& t : info.topics) {
        if (t.type == "sensor_msgs/Image" || t.type == "sensor_msgs/CompressedImage") images.push_back(t.name);
      }
      if (images.size() != 1) {
        throw InputError(path, 0,
                         std::string(images.empty() ? "has no image topic" : "has several image topics") +
                             "; choose one with --image-topic. Topics:" + topics);
      }
      topic = images.front();
    } else {
      const auto it = std::find_if(info.topics.begin(), info.topics.end(), [&](const BagTopic& t) { return t.name == topic; });
      if (it == info.topics.end()) throw InputError(path, 0, "no topic '" + topic + "' (--image-topic). Topics:" + topics);
      if (it->type != "sensor_msgs/Image" && it->type != "sensor_msgs/CompressedImage") {
        throw InputError(path, 0, "topic '" + topic + "' holds " + it->type + ", expected sensor_msgs/Image or CompressedImage");
      }
    }
    std::string calib_source;
    if (!o.calibration.empty()) {
      calibration_ = ReadCalibration(o.calibration);
      calib_source = o.calibration;
    } else {
      std::optional<CameraCalibration> c = info.calibration;
      std::string dmodel = info.distortion_model;
      if (!o.info_topic.empty()) {
        const BagCameraInfo ci = ReadBagCameraInfo(path, o.info_topic);
        c = ci.calibration;
        dmodel = ci.distortion_model;
      }
      if (!c) throw InputError(path, 0, "has no sensor_msgs/CameraInfo: give --calib camera.yaml. Topics:" + topics);
      if (!dmodel.empty() && dmodel != "plumb_bob" && dmodel != "equidistant") {
        throw InputError(path, 0,
                         "CameraInfo distortion model '" + dmodel +
                             "' is not supported (plumb_bob, equidistant); give --calib camera.yaml");
      }
      calibration_ = *c;
      calibration_.fps = 30.0;
      for (const BagTopic& t : info.topics) {
        if (t.name == topic && t.RateHz() > 0.0) calibration_.fps = t.RateHz();
      }
      calib_source = "CameraInfo";
    }
    calibration_.Check(path);
    frames_ = std::make_unique<BagImageSource>(path, topic);
    topic_ = topic;
    // Check the size on the first frame, and keep it for the run.
    first_ = frames_->Next(&first_warning_);
    if (first_) CheckFirstFrame(path + " (" + topic + ")", first_->grey, calibration_, calib_source);
  }
  size_t size() const override { return frames_->size(); }
  bool Next(InputFrame* f) override {
    std::optional<BagFrame> b;
    f->warning.clear();
    if (first_) {
      b = std::move(first_);
      first_.reset();
      f->warning = first_warning_;
    } else {
      b = frames_->Next(&f->warning);
    }
    if (!b) return false;
    f->stamp = b->stamp;
    f->grey = b->grey;
    if (!f->grey.empty() && (f->grey.cols != calibration_.image_width || f->grey.rows != calibration_.image_height)) {
      f->warning = path_ + " (" + topic_ + ") at " + std::to_string(b->stamp) + " s: " + SizeText(f->grey.cols, f->grey.rows) +
                   " does not match the calibration, skipped";
      f->grey.release();
    }
    return true;
  }
  const CameraCalibration& calibration() const override { return calibration_; }
  const std::optional<RoomDictionary>& rooms() const override { return rooms_; }
  std::string name() const override { return path_; }
  std::string kind() const override { return "ROS1 bag"; }
  std::string stopped() const override { return frames_->stopped(); }

 private:
  std::string path_, topic_;
  CameraCalibration calibration_;
  std::optional<RoomDictionary> rooms_;
  std::unique_ptr<BagImageSource> frames_;
  std::optional<BagFrame> first_;
  std::string first_warning_;
};

class VideoSource : public FrameSource {
 public:
  VideoSource(const std::string& path, const InputOptions& o) : path_(path), fps_(o.fps), rooms_(RoomsOption(o)) {
    {
      // OpenCV tries each backend and logs every refusal; the error below says it once.
      const auto level = cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
      // File backends only: CAP_ANY also probes cameras (libusb), which a path never is.
      bool opened = false;
      for (const int api : {cv::CAP_FFMPEG, cv::CAP_OPENCV_MJPEG}) {
        if (!opened) opened = video_.open(path, api) && video_.isOpened();
      }
      cv::utils::logging::setLogLevel(level);
      if (!opened) throw InputError(path, 0, "is not a folder, a .bag or a video OpenCV can open");
    }
    std::string calib = o.calibration;
    if (calib.empty()) {
      const fs::path beside = fs::path(path).parent_path() / "camera.yaml";
      if (!fs::is_regular_file(beside)) {
        throw InputError(path, 0, "a video needs its calibration: give --calib camera.yaml (or put camera.yaml beside it)");
      }
      calib = beside.string();
    }
    calibration_ = ReadCalibration(calib);
    const double container_fps = video_.get(cv::CAP_PROP_FPS);
    if (fps_ > 0.0) calibration_.fps = fps_;
    else if (container_fps > 0.0 && std::isfinite(container_fps)) calibration_.fps = container_fps;
    const double n = video_.get(cv::CAP_PROP_FRAME_COUNT);
    size_ = n > 0.0 && std::isfinite(n) ? static_cast<size_t>(n) : 0;
    if (!ReadFrame(&first_)) throw InputError(path, 0, "the video has no frame OpenCV can decode");
    CheckFirstFrame(path, first_.grey, calibration_, calib);
    have_first_ = true;
  }
  size_t size() const override { return size_; }
  bool Next(InputFrame* f) override {
    if (have_first_) {
      *f = first_;
      have_first_ = false;
      return true;
    }
    return ReadFrame(f);
  }
  const CameraCalibration& calibration() const override { return calibration_; }
  const std::optional<RoomDictionary>& rooms() const override { return rooms_; }
  std::string name() const override { return path_; }
  std::string kind() const override { return "video"; }
  std::string stopped() const override {
    return size_ && index_ < size_ ? path_ + ": the video ended after " + std::to_string(index_) + " of " +
                                         std::to_string(size_) + " frames"
                                   : std::string();
  }

 private:
  bool ReadFrame(InputFrame* f) {
    cv::Mat image;
    if (!video_.read(image) || image.empty()) return false;
    const double msec = video_.get(cv::CAP_PROP_POS_MSEC);
    // Container stamps when they are there and move on; frame index / fps otherwise.
    double stamp = static_cast<double>(index_) / calibration_.fps;
    if (fps_ <= 0.0 && std::isfinite(msec) && msec > 0.0 && msec * 1e-3 > last_stamp_) stamp = msec * 1e-3;
    if (index_ > 0 && stamp <= last_stamp_) stamp = last_stamp_ + 1.0 / calibration_.fps;
    last_stamp_ = stamp;
    ++index_;
    f->stamp = stamp;
    f->warning.clear();
    f->grey = ToGrey8(image);
    if (f->grey.cols != calibration_.image_width || f->grey.rows != calibration_.image_height) {
      f->warning = path_ + " frame " + std::to_string(index_ - 1) + ": " + SizeText(f->grey.cols, f->grey.rows) +
                   " does not match the calibration, skipped";
      f->grey.release();
    }
    return true;
  }

  std::string path_;
  double fps_ = 0.0;
  cv::VideoCapture video_;
  CameraCalibration calibration_;
  std::optional<RoomDictionary> rooms_;
  size_t size_ = 0, index_ = 0;
  double last_stamp_ = -1.0;
  InputFrame first_;
  bool have_first_ = false;
};

}  // namespace

std::unique_ptr<FrameSource> OpenInput(const std::string& path, const InputOptions& options) {
  if (!fs::exists(path)) throw InputError(path, 0, "does not exist");
  if (fs::is_directory(path)) return std::make_unique<FolderSource>(path, options);
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".bag") return std::make_unique<BagSource>(path, options);
  return std::make_unique<VideoSource>(path, options);
}

std::unique_ptr<FrameSource> OpenSequenceFolder(const std::string& folder) {
  if (!fs::is_directory(folder)) throw InputError(folder, 0, "is not a sequence folder");
  return std::make_unique<FolderSource>(folder, InputOptions{});
}

}  // namespace mhslam::slam
