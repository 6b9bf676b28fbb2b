// Every input kind `mhslam run` reads, end to end on one rendered sequence: the
// sequence folder, the same frames as a ROS1 bag, a TUM RGB-D folder, an EuRoC folder
// and an MJPEG video; the real bag of ../shared/testdata; bad inputs; an interrupt.
#include <csignal>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "core/file_util.h"
#include "core/trajectory_io.h"
#include "eval/pose_error.h"
#include "slam/marker_detector.h"
#include "slam/run.h"
#include "slam/sequence.h"
#include "slam/sources.h"
#include "tests/testing.h"
#include "tests/testing_sources.h"
#include "synth/scene_io.h"
#include "synth/sequence_writer.h"

namespace mhslam::slam {
namespace {
namespace fs = std::filesystem;

constexpr int kFrames = 120;  // 4 s of marker_wall_small: marker start, then walking

class Inputs : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = new testing::TempDir();
    // Rendered once at 1 sample a pixel with its bag, cached across test processes
    // (the renderer reuses a folder whose scene, seed and options match).
    const std::string scene_path = mhslam::testing::SourcePath("scenes/marker_wall_small.yaml");
    const std::string text = ReadFile(scene_path);
    synth::RenderSequenceOptions o;
    o.out_dir = mhslam::testing::TestCacheDir() + "/marker_wall_small_1spp_inputs";
    o.frames = kFrames;
    o.spp = 1;
    o.bag = true;
    o.quiet = true;
    synth::RenderSequence(synth::ParseScene(text, scene_path), text, o);
    seq_ = new std::string(o.out_dir);
  }
  static void TearDownTestSuite() {
    delete seq_;
    delete tmp_;
  }

  // The input paths under test share one start: the first marker that can start a map
  // (no wait for a bigger one: SlamOptions::init_max_wait_s), so that the 4 s clip, and
  // the shorter pieces some tests cut from it, are tracked from the marker start.
  static RunOptions Options(const std::string& out) {
    RunOptions o;
    o.out_dir = out;
    o.quiet = true;
    o.slam.init_max_wait_s = 0.0;
    return o;
  }
  static RunSummary Run(FrameSource* source, const std::string& out) {
    RunOptions o = Options(out);
    if (const auto& rooms = source->rooms()) {
      o.slam.markers.dictionary = rooms->dictionary;
      o.slam.markers.marker_size = rooms->marker_size;
    }
    return RunSlam(source, o);
  }
  static Trajectory Folder() {
    static const Trajectory* t = [] {
      auto src = OpenInput(*seq_);
      Run(src.get(), tmp_->File("folder"));
      return new Trajectory(ReadTrajectory(tmp_->File("folder/trajectory.txt")));
    }();
    return *t;
  }
  static double Ate(const Trajectory& est) {
    return eval::ComputeAte(ReadTrajectory(*seq_ + "/groundtruth.txt"), est, eval::AteOptions{}).stats.rmse;
  }
  static void ExpectSameTrajectory(const Trajectory& a, const Trajectory& b, double stamp_tol) {
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_NEAR(a.stamps[i], b.stamps[i], stamp_tol) << i;
      EXPECT_THAT(a.pose(i), testing::IsNearPose(b.pose(i), 1e-6)) << i;
    }
  }
  // The sequence's frames listed as `list` in `folder`, images linked, stamps by `line`.
  static std::vector<std::pair<double, std::string>> Frames() {
    std::vector<std::pair<double, std::string>> f;
    std::ifstream in(*seq_ + "/images.txt");
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      std::istringstream ls(line);
      double t;
      std::string p;
      ls >> t >> p;
      f.emplace_back(t, p);
    }
    return f;
  }

  // The message OpenInput throws for `path`, or "(no error)".
  static std::string OpenError(const std::string& path, const InputOptions& io = {}) {
    try {
      OpenInput(path, io);
    } catch (const InputError& e) {
      return e.what();
    }
    return "(no error)";
  }
  // The sequence's own calibration and room dictionary, by flag.
  static InputOptions Calibrated() {
    InputOptions io;
    io.calibration = *seq_ + "/camera.yaml";
    io.rooms = *seq_ + "/rooms.yaml";
    return io;
  }

  static testing::TempDir* tmp_;
  static std::string* seq_;
};
testing::TempDir* Inputs::tmp_ = nullptr;
std::string* Inputs::seq_ = nullptr;

TEST_F(Inputs, FolderTracksTheRenderedSequence) {
  const Trajectory t = Folder();
  // a sanity bound: accuracy is asserted on whole sequences (slam_system_test)
  EXPECT_GE(t.size(), static_cast<size_t>(0.9 * kFrames));
  const double ate = Ate(t);
  RecordProperty("folder_ate", std::to_string(ate));
  EXPECT_LE(ate, 0.05 * ReadTrajectory(*seq_ + "/groundtruth.txt").PathLength());
}

TEST_F(Inputs, BagGivesTheFolderTrajectory) {
  auto src = OpenInput(*seq_ + "/sequence.bag");
  EXPECT_EQ(src->kind(), "ROS1 bag");
  EXPECT_EQ(src->size(), static_cast<size_t>(kFrames));
  EXPECT_DOUBLE_EQ(src->calibration().fx, 612.41);  // from the bag's CameraInfo
  RunOptions o = Options(tmp_->File("bag"));
  // the bag has no room dictionary: the scene's dictionary and size by flag
  const auto rooms = ReadRoomDictionary(*seq_ + "/rooms.yaml");
  o.slam.markers.dictionary = rooms.dictionary;
  o.slam.markers.marker_size = rooms.marker_size;
  RunSlam(src.get(), o);
  ExpectSameTrajectory(Folder(), ReadTrajectory(tmp_->File("bag/trajectory.txt")), 1e-6);
}

TEST_F(Inputs, TumFolderNeedsACalibrationAndGivesTheFolderTrajectory) {
  const fs::path tum = tmp_->File("tum");
  fs::create_directories(tum / "rgb");
  std::string list = "# color images\n# file: 'rendered'\n# timestamp filename\n";
  for (const auto& [t, p] : Frames()) {
    const std::string name = "rgb/" + fs::path(p).filename().string();
    fs::create_symlink(fs::absolute(fs::path(*seq_) / p), tum / name);
    char line[64];
    std::snprintf(line, sizeof(line), "%.6f ", t);
    list += line + name + "\n";
  }
  WriteFileAtomic((tum / "rgb.txt").string(), list);
  EXPECT_EQ(DetectFolderLayout(tum.string()), FolderLayout::kTum);
  EXPECT_NE(OpenError(tum.string()).find("--calib"), std::string::npos);  // no calibration: says how to give one
  auto src = OpenInput(tum.string(), Calibrated());
  EXPECT_EQ(src->kind(), "TUM RGB-D folder");
  ASSERT_TRUE(src->rooms().has_value());
  Run(src.get(), tmp_->File("tum_out"));
  ExpectSameTrajectory(Folder(), ReadTrajectory(tmp_->File("tum_out/trajectory.txt")), 2e-6);
}

TEST_F(Inputs, TumFreiburgFolderNamesItsCamera) {
  const fs::path tum = tmp_->File("rgbd_dataset_freiburg2_desk");
  fs::create_directories(tum);
  WriteFileAtomic((tum / "rgb.txt").string(), "1311868164.363181 rgb/1311868164.363181.png\n");
  const Sequence s(tum.string());
  EXPECT_EQ(s.layout(), FolderLayout::kTum);
  EXPECT_DOUBLE_EQ(s.calibration().fx, 520.9);
  EXPECT_DOUBLE_EQ(s.calibration().distortion[0], 0.2312);
  EXPECT_NEAR(s.frame(0).stamp, 1311868164.363181, 1e-6);
}

TEST_F(Inputs, EurocFolderReadsSensorYamlAndGivesTheFolderTrajectory) {
  const fs::path cam0 = fs::path(tmp_->File("euroc")) / "mav0" / "cam0";
  fs::create_directories(cam0 / "data");
  const CameraCalibration k = ReadCalibration(*seq_ + "/camera.yaml");
  char sensor[1024];
  std::snprintf(sensor, sizeof(sensor),
                "%%YAML:1.0\n# General sensor definitions.\nsensor_type: camera\ncomment: rendered\n"
                "T_BS:\n  cols: 4\n  rows: 4\n  data: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, "
                "0.0, 0.0, 0.0, 1.0]\nrate_hz: %g\nresolution: [%d, %d]\ncamera_model: pinhole\n"
                "intrinsics: [%.17g, %.17g, %.17g, %.17g]\ndistortion_model: radial-tangential\n"
                "distortion_coefficients: [0.0, 0.0, 0.0, 0.0]\n",
                k.fps, k.image_width, k.image_height, k.fx, k.fy, k.cx, k.cy);
  WriteFileAtomic((cam0 / "sensor.yaml").string(), sensor);
  std::string csv = "#timestamp [ns],filename\n";
  for (const auto& [t, p] : Frames()) {
    const long long ns = std::llround(t * 1e9);
    const std::string name = std::to_string(ns) + ".png";
    fs::create_symlink(fs::absolute(fs::path(*seq_) / p), cam0 / "data" / name);
    csv += std::to_string(ns) + "," + name + "\r\n";  // as the dataset has it
  }
  WriteFileAtomic((cam0 / "data.csv").string(), csv);
  InputOptions io;
  io.rooms = *seq_ + "/rooms.yaml";
  auto src = OpenInput(tmp_->File("euroc"), io);
  EXPECT_EQ(src->kind(), "EuRoC folder");
  EXPECT_DOUBLE_EQ(src->calibration().fx, k.fx);
  EXPECT_EQ(src->calibration().image_width, k.image_width);
  Run(src.get(), tmp_->File("euroc_out"));
  ExpectSameTrajectory(Folder(), ReadTrajectory(tmp_->File("euroc_out/trajectory.txt")), 1e-6);

  // a sensor.yaml that says another camera model names the file and the key
  WriteFileAtomic((cam0 / "sensor.yaml").string(), "camera_model: omni\nintrinsics: [1, 1, 1, 1]\nresolution: [640, 480]\n");
  const std::string e = OpenError(tmp_->File("euroc"));
  EXPECT_NE(e.find("camera_model"), std::string::npos) << e;
  EXPECT_NE(e.find("sensor.yaml"), std::string::npos) << e;
}

TEST_F(Inputs, VideoTracksWithItsContainerStamps) {
  const std::string video = tmp_->File("walk.avi");
  {
    cv::VideoWriter w(video, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30.0, cv::Size(640, 480), true);
    ASSERT_TRUE(w.isOpened());
    for (const auto& [t, p] : Frames()) w.write(cv::imread(*seq_ + "/" + p, cv::IMREAD_COLOR));
  }
  EXPECT_NE(OpenError(video).find("--calib"), std::string::npos);  // no calibration: says how to give one
  auto src = OpenInput(video, Calibrated());
  EXPECT_EQ(src->kind(), "video");
  const RunSummary s = Run(src.get(), tmp_->File("video_out"));
  EXPECT_EQ(s.frames, static_cast<size_t>(kFrames));
  EXPECT_GE(s.TrackedRatio(), 0.9);
  // stamps: frame i at i / 30 s from the container
  const auto stats = nlohmann::json::parse(ReadFile(tmp_->File("video_out/stats.json")));
  for (const auto& f : stats["frames"]) {
    EXPECT_NEAR(f["stamp"].get<double>(), f["index"].get<double>() / 30.0, 1e-3) << f["index"];
  }
  Trajectory est = ReadTrajectory(tmp_->File("video_out/trajectory.txt"));
  const Trajectory gt = ReadTrajectory(*seq_ + "/groundtruth.txt");
  for (double& t : est.stamps) t += gt.stamps[0];
  // JPEG-compressed frames track about as well as the PNGs
  const double ate = Ate(est), folder = Ate(Folder());
  RecordProperty("video_ate", std::to_string(ate));
  EXPECT_LE(ate, std::max(3.0 * folder, 0.03)) << "folder " << folder;
}

TEST_F(Inputs, RealBagRunsWithItsCameraInfo) {
  if (!testing::RequireTestdata("bags/aruco_images.bag")) return;
  auto src = OpenInput(testing::TestdataPath("bags/aruco_images.bag"));
  EXPECT_NEAR(src->calibration().fx, 1014.343, 1e-3);
  EXPECT_EQ(src->calibration().image_width, 1280);
  RunOptions o;
  o.out_dir = tmp_->File("real");
  o.quiet = true;
  o.slam.markers.dictionary = "DICT_5X5_1000";
  o.slam.markers.marker_size = 0.145;
  const RunSummary s = RunSlam(src.get(), o);
  EXPECT_EQ(s.frames, 1u);
  EXPECT_EQ(s.skipped, 0u);
  const auto stats = nlohmann::json::parse(ReadFile(tmp_->File("real/stats.json")));
  EXPECT_EQ(stats["input_kind"], "ROS1 bag");
  ASSERT_EQ(stats["frames"].size(), 1u);
  EXPECT_EQ(stats["frames"][0]["markers"], 7);  // the seven DICT_5X5_1000 markers, through `run`'s front end
}

TEST_F(Inputs, BadInputsNameWhatWasExpected) {
  EXPECT_NE(OpenError(tmp_->File("nothing")).find("does not exist"), std::string::npos);
  fs::create_directories(tmp_->File("empty"));
  EXPECT_NE(OpenError(tmp_->File("empty")).find("rgb.txt"), std::string::npos);
  InputOptions topic;
  topic.image_topic = "/camera/nope";
  const std::string m = OpenError(*seq_ + "/sequence.bag", topic);
  EXPECT_NE(m.find("/camera/nope"), std::string::npos) << m;
  EXPECT_NE(m.find("/camera/color/image_raw"), std::string::npos) << m;  // lists the topics there are
  // a calibration for another image size: an error before any work
  CameraCalibration k = ReadCalibration(*seq_ + "/camera.yaml");
  k.image_width = 1280;
  k.image_height = 720;
  WriteCalibration(tmp_->File("wrong.yaml"), k);
  InputOptions wrong;
  wrong.calibration = tmp_->File("wrong.yaml");
  for (const std::string& in : {*seq_, *seq_ + "/sequence.bag"}) {
    const std::string e = OpenError(in, wrong);
    EXPECT_NE(e.find("640x480"), std::string::npos) << e;
    EXPECT_NE(e.find("1280x720"), std::string::npos) << e;
  }
  WriteFileAtomic(tmp_->File("notes.txt"), "not a video\n");
  EXPECT_NE(OpenError(tmp_->File("notes.txt")).find("is not a folder, a .bag or a video"), std::string::npos);
}

using testing::WrappedSource;

// Raises SIGINT when frame `at` is read, as Ctrl-C would.
class InterruptingSource : public WrappedSource {
 public:
  InterruptingSource(std::unique_ptr<FrameSource> inner, size_t at) : WrappedSource(std::move(inner)), at_(at) {}
  bool Next(InputFrame* f) override {
    if (++n_ == at_) std::raise(SIGINT);
    return WrappedSource::Next(f);
  }

 private:
  size_t at_, n_ = 0;
};

TEST_F(Inputs, InterruptWritesWhatWasTrackedMarkedIncomplete) {
  InterruptingSource src(OpenInput(*seq_), 40);
  const RunSummary s = Run(&src, tmp_->File("interrupted"));
  EXPECT_TRUE(s.interrupted);
  EXPECT_GE(s.frames, 35u);
  EXPECT_LE(s.frames, 40u);
  const auto stats = nlohmann::json::parse(ReadFile(tmp_->File("interrupted/stats.json")));
  EXPECT_FALSE(stats["complete"].get<bool>());
  EXPECT_TRUE(stats["interrupted"].get<bool>());
  const Trajectory t = ReadTrajectory(tmp_->File("interrupted/trajectory.txt"));
  EXPECT_GE(t.size(), 30u);
  // the process handler is back: SIG_DFL would end the test binary, so check by name
  void (*h)(int) = std::signal(SIGINT, SIG_DFL);
  EXPECT_EQ(h, SIG_DFL);
}

// Faults a recording can have, injected into the rendered sequence.
class FaultySource : public WrappedSource {
 public:
  using WrappedSource::WrappedSource;
  bool Next(InputFrame* f) override {
    if (!WrappedSource::Next(f)) return false;
    const size_t i = n_++;
    if (i % 9 == 4) return Next(f);                             // dropped frames
    if (i == 30) f->stamp = last_;                              // a repeated stamp
    if (i == 50) f->stamp -= 1.0;                               // one out of order
    if (i >= 60 && i < 66) f->grey.setTo(0);                    // 0.2 s of black
    if (i >= 66 && i < 69) f->grey.setTo(255);                  // then saturated
    if (i >= 80 && i < 86) cv::blur(f->grey, f->grey, cv::Size(21, 21));  // heavy blur
    if (i == 90) f->grey = cv::Mat();                           // an unreadable one
    if (f->grey.empty() && f->warning.empty()) f->warning = "frame 90 unreadable";
    last_ = std::max(last_, f->stamp);
    return true;
  }

 private:
  size_t n_ = 0;
  double last_ = -1.0;
};

TEST_F(Inputs, FaultsAreSkippedOrLostNeverACrash) {
  FaultySource src(OpenInput(*seq_));
  const RunSummary s = Run(&src, tmp_->File("faults"));
  // 120 frames, 13 dropped; the repeated and the out-of-order stamp and the unreadable
  // frame are skipped and counted
  EXPECT_EQ(s.frames, 107u);
  EXPECT_EQ(s.skipped, 3u);
  const auto stats = nlohmann::json::parse(ReadFile(tmp_->File("faults/stats.json")));
  EXPECT_TRUE(stats["complete"].get<bool>());
  int lost_in_black = 0;
  for (const auto& f : stats["frames"]) {
    const double t = f["stamp"].get<double>() - stats["frames"][0]["stamp"].get<double>();
    if (t >= 60.0 / 30 && t < 66.0 / 30) lost_in_black += f["state"] == "tracking" ? 0 : 1;
  }
  EXPECT_GE(lost_in_black, 4);  // black frames are not tracked
  // and what was tracked stays near the truth
  const Trajectory t = ReadTrajectory(tmp_->File("faults/trajectory.txt"));
  EXPECT_GE(t.size(), 70u);
  const double ate = Ate(t);
  RecordProperty("faults_ate", std::to_string(ate));
  EXPECT_LE(ate, 0.2);
}

// Half of the markers' views covered: each marker is hidden, behind a grey card over it
// and its margin, in a fixed-seed half of the 0.5-second windows (markers come and go as
// a person walking past, a door or a cart would hide them).
class OccludingSource : public WrappedSource {
 public:
  explicit OccludingSource(std::unique_ptr<FrameSource> inner, const MarkerDetectorOptions& o)
      : WrappedSource(std::move(inner)), detector_(o, calibration()) {}
  bool Next(InputFrame* f) override {
    if (!WrappedSource::Next(f)) return false;
    const size_t window = n_++ / 15;
    if (f->grey.empty()) return true;
    for (const MarkerObservation& m : detector_.Detect(f->grey)) {
      ++seen_;
      uint32_t h = static_cast<uint32_t>(m.id) * 2654435761u ^ static_cast<uint32_t>(window) * 40503u;
      h ^= h >> 15;
      h *= 2246822519u;
      h ^= h >> 13;
      if (h & 1u) continue;
      ++hidden_;
      Eigen::Vector2d centre = Eigen::Vector2d::Zero();
      for (const auto& c : m.corners_px) centre += c / 4.0;
      std::vector<cv::Point> card;
      for (const auto& c : m.corners_px) {
        const Eigen::Vector2d p = centre + 1.7 * (c - centre);  // the marker and its white margin
        card.emplace_back(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
      }
      cv::fillConvexPoly(f->grey, card, cv::Scalar(128));
    }
    return true;
  }
  size_t seen() const { return seen_; }
  size_t hidden() const { return hidden_; }

 private:
  MarkerDetector detector_;
  size_t n_ = 0, seen_ = 0, hidden_ = 0;
};

TEST_F(Inputs, HalfTheMarkersOccludedTracksWithBoundedError) {
  const auto rooms = ReadRoomDictionary(*seq_ + "/rooms.yaml");
  MarkerDetectorOptions mo;
  mo.dictionary = rooms.dictionary;
  mo.marker_size = rooms.marker_size;
  OccludingSource src(OpenInput(*seq_), mo);
  const RunSummary s = Run(&src, tmp_->File("occluded"));
  EXPECT_EQ(s.frames, static_cast<size_t>(kFrames));
  // about half of the marker views were covered
  ASSERT_GT(src.seen(), 100u);
  EXPECT_NEAR(static_cast<double>(src.hidden()) / src.seen(), 0.5, 0.15) << src.hidden() << " of " << src.seen();
  const auto stats = nlohmann::json::parse(ReadFile(tmp_->File("occluded/stats.json")));
  EXPECT_TRUE(stats["complete"].get<bool>());
  const Trajectory t = ReadTrajectory(tmp_->File("occluded/trajectory.txt"));
  // Measured (1 spp, a wall where markers are nearly all there is to track): 78 of 120
  // frames tracked, ATE 0.22 m (114 and 0.09 m with every marker in view). Frames are
  // lost where only markers never placed while tracking are in view: nothing places
  // them (a new map, merged later, would). One frame right after a short loss takes a
  // small head-on marker's flipped solution, whose error ratio (0.05 vs 0.39 px) passed
  // as unambiguous: 1.4 m off. Gating such views by the reachable poses removes it here
  // but costs the corridor its marker corrections after drift (ci ATE 0.23 -> 1.2 m).
  RecordProperty("occluded_tracked", std::to_string(t.size()));
  EXPECT_GE(t.size(), static_cast<size_t>(0.6 * kFrames));
  const double ate = Ate(t);
  RecordProperty("occluded_ate", std::to_string(ate));
  EXPECT_LE(ate, 0.3);
}

// A bag cut short runs on its intact frames, and the run says where the bag stopped.
TEST_F(Inputs, CutBagRunsOnItsIntactFramesAndSaysWhereItStopped) {
  const std::string bytes = ReadFile(*seq_ + "/sequence.bag");
  const std::string cut = tmp_->Write("cut.bag", bytes.substr(0, bytes.size() * 6 / 10));
  InputOptions io;
  io.rooms = *seq_ + "/rooms.yaml";
  auto src = OpenInput(cut, io);
  EXPECT_GT(src->size(), static_cast<size_t>(kFrames / 2));
  EXPECT_LT(src->size(), static_cast<size_t>(kFrames * 6 / 10 + 1));
  const RunSummary s = Run(src.get(), tmp_->File("cut"));
  EXPECT_EQ(s.frames, src->size());
  EXPECT_THAT(s.stopped, ::testing::HasSubstr("cut short"));
  const auto stats = nlohmann::json::parse(ReadFile(tmp_->File("cut/stats.json")));
  EXPECT_THAT(stats["stopped"].get<std::string>(), ::testing::HasSubstr("damaged"));
  const Trajectory t = ReadTrajectory(tmp_->File("cut/trajectory.txt"));
  EXPECT_GE(t.size(), static_cast<size_t>(0.9 * s.frames));
  EXPECT_LE(Ate(t), 0.05 * ReadTrajectory(*seq_ + "/groundtruth.txt").PathLength());
}

}  // namespace
}  // namespace mhslam::slam
