// Bags in: a real recording (one JPEG frame, CameraInfo; ../shared/testdata/README.md)
// and a rendered one, through the same path `mhslam run` will use.
#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/file_util.h"
#include "core/trajectory_io.h"
#include "slam/bag_source.h"
#include "slam/marker_detector.h"
#include "tests/testing_synth.h"

namespace mhslam::slam {
namespace {

TEST(Bag, RealRecordingCalibrationFrameAndMarkers) {
  if (!testing::RequireTestdata("bags/aruco_images.bag")) return;
  const std::string bag = testing::TestdataPath("bags/aruco_images.bag");
  const BagInfo info = ReadBagInfo(bag);
  const auto topic = [&](const std::string& name) {
    return std::find_if(info.topics.begin(), info.topics.end(), [&](const BagTopic& t) { return t.name == name; });
  };
  const auto images = topic("/raspicam_node/image/compressed");
  const auto infos = topic("/raspicam_node/camera_info");
  ASSERT_NE(images, info.topics.end());
  ASSERT_NE(infos, info.topics.end());
  EXPECT_EQ(images->type, "sensor_msgs/CompressedImage");
  EXPECT_EQ(images->count, 1u);
  EXPECT_EQ(infos->count, 15u);
  ASSERT_TRUE(info.calibration.has_value());
  EXPECT_EQ(info.distortion_model, "plumb_bob");
  EXPECT_NEAR(info.calibration->fx, 1014.343, 1e-3);
  EXPECT_NEAR(info.calibration->cy, 469.566, 1e-3);
  EXPECT_NEAR(info.calibration->distortion[0], 0.15700580, 1e-7);

  BagImageSource source(bag, "/raspicam_node/image/compressed");
  ASSERT_EQ(source.size(), 1u);
  const auto frame = source.Next();
  ASSERT_TRUE(frame.has_value());
  EXPECT_EQ(frame->grey.cols, 1280);
  EXPECT_EQ(frame->grey.rows, 960);
  EXPECT_NEAR(frame->stamp, 1491682360.314, 0.01);
  EXPECT_FALSE(source.Next().has_value());

  MarkerDetectorOptions o;
  o.dictionary = "DICT_5X5_1000";
  o.marker_size = 0.145;
  CameraCalibration k = *info.calibration;
  k.fps = 30.0;
  std::vector<int> ids;
  for (const auto& m : MarkerDetector(o, k).Detect(frame->grey)) ids.push_back(m.id);
  std::sort(ids.begin(), ids.end());
  EXPECT_EQ(ids, (std::vector<int>{100, 103, 106, 107, 110, 111, 112}));
}

TEST(Bag, RenderedBagGivesTheFolderFrames) {
  testing::TempDir tmp;
  const std::string out = testing::RenderSmallSequence(tmp, 3, true);
  const BagInfo info = ReadBagInfo(out + "/sequence.bag");
  ASSERT_TRUE(info.calibration.has_value());
  EXPECT_DOUBLE_EQ(info.calibration->fx, 612.41);
  BagImageSource source(out + "/sequence.bag", "/camera/color/image_raw");
  for (int i = 0; i < 3; ++i) {
    const auto frame = source.Next();
    ASSERT_TRUE(frame.has_value());
    char name[32];
    std::snprintf(name, sizeof(name), "/images/%06d.png", i);
    cv::Mat png;
    cv::cvtColor(cv::imread(out + name, cv::IMREAD_COLOR), png, cv::COLOR_BGR2GRAY);
    // rgb8 -> grey in the bag path, PNG (BGR) -> grey with the same conversion: same pixels
    EXPECT_EQ(cv::norm(png, frame->grey, cv::NORM_INF), 0.0) << i;
  }
  // the ground truth in the bag is the folder's groundtruth.txt
  const Trajectory gt = ReadTrajectory(out + "/groundtruth.txt");
  const Trajectory poses = ReadBagPoses(out + "/sequence.bag", "/ground_truth/pose");
  ASSERT_EQ(poses.size(), gt.size());
  for (size_t i = 0; i < gt.size(); ++i) {
    EXPECT_NEAR(poses.stamps[i], gt.stamps[i], 1e-6);
    EXPECT_THAT(poses.pose(i), testing::IsNearPose(gt.pose(i), 1e-9));
  }
  EXPECT_THROW(ReadBagPoses(out + "/sequence.bag", "/camera/color/image_raw"), InputError);
  EXPECT_THROW(BagImageSource(out + "/sequence.bag", "/no/such/topic"), InputError);
  EXPECT_THROW(ReadBagInfo(tmp.Write("bad.bag", "not a bag")), InputError);
}

// The frames a bag gives, as grey images, and where it stopped.
std::vector<cv::Mat> BagFrames(const std::string& bag, std::string* stopped) {
  BagImageSource source(bag, "/camera/color/image_raw");
  std::vector<cv::Mat> frames;
  while (const auto f = source.Next()) frames.push_back(f->grey);
  *stopped = source.stopped();
  return frames;
}

cv::Mat FolderFrame(const std::string& seq, size_t i) {
  char name[32];
  std::snprintf(name, sizeof(name), "/images/%06zu.png", i);
  cv::Mat grey;
  cv::cvtColor(cv::imread(seq + name, cv::IMREAD_COLOR), grey, cv::COLOR_BGR2GRAY);
  return grey;
}

size_t ImageCount(const BagInfo& info) {
  for (const BagTopic& t : info.topics) {
    if (t.name == "/camera/color/image_raw") return t.count;
  }
  return 0;
}

constexpr int kDamageFrames = 8;

// A bag cut short, corrupt after some record or never indexed: every intact message is
// read (the first frames, pixel for pixel), and a warning says where it stopped.
class DamagedBag : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override { seq_ = testing::RenderSmallSequence(tmp_, kDamageFrames, true, GetParam()); }
  std::string Write(const std::string& name, const std::string& bytes) const { return tmp_.Write(name, bytes); }
  // Reads `bag`, checks its frames are the folder's first ones and returns their count.
  size_t ExpectFolderPrefix(const std::string& bag, std::string* stopped) const {
    const std::vector<cv::Mat> frames = BagFrames(bag, stopped);
    for (size_t i = 0; i < frames.size(); ++i) {
      EXPECT_EQ(cv::norm(FolderFrame(seq_, i), frames[i], cv::NORM_INF), 0.0) << bag << " frame " << i;
    }
    return frames.size();
  }
  testing::TempDir tmp_;
  std::string seq_;
};

TEST_P(DamagedBag, IntactMessagesAreReadAndTheWarningSaysWhereItStopped) {
  const std::string bag = seq_ + "/sequence.bag";
  const std::string bytes = ReadFile(bag);
  std::string stopped;
  // whole: through rosbag_storage, no warning
  EXPECT_EQ(ExpectFolderPrefix(bag, &stopped), static_cast<size_t>(kDamageFrames));
  EXPECT_EQ(stopped, "");
  EXPECT_EQ(ReadBagInfo(bag).stopped, "");

  // cut in the middle of a chunk: the chunks before it, and for an uncompressed chunk
  // its whole records
  const std::string half = Write("half.bag", bytes.substr(0, bytes.size() / 2));
  const BagInfo info = ReadBagInfo(half);
  EXPECT_GE(ImageCount(info), 2u) << info.stopped;
  EXPECT_LT(ImageCount(info), static_cast<size_t>(kDamageFrames));
  ASSERT_TRUE(info.calibration.has_value());
  EXPECT_DOUBLE_EQ(info.calibration->fx, 612.41);
  EXPECT_THAT(info.stopped, ::testing::HasSubstr("damaged"));
  EXPECT_THAT(info.stopped, ::testing::HasSubstr("cut short"));
  EXPECT_THAT(info.stopped, ::testing::HasSubstr("stopped at"));
  EXPECT_EQ(ExpectFolderPrefix(half, &stopped), ImageCount(info));
  EXPECT_EQ(stopped, info.stopped);
  EXPECT_EQ(BagImageSource(half, "/camera/color/image_raw").size(), ImageCount(info));
  std::string pose_warning;
  // a frame's pose is written after it, and may be in the next chunk
  EXPECT_GE(ReadBagPoses(half, "/ground_truth/pose", &pose_warning).size() + 1, ImageCount(info));
  EXPECT_THAT(pose_warning, ::testing::HasSubstr("cut short"));

  // cut in the index after the last chunk: every frame
  const std::string tail = Write("tail.bag", bytes.substr(0, bytes.size() - 3));
  EXPECT_EQ(ExpectFolderPrefix(tail, &stopped), static_cast<size_t>(kDamageFrames));
  EXPECT_THAT(stopped, ::testing::HasSubstr("damaged"));

  // never indexed (a recorder killed before it closed the bag): every frame
  std::string active = bytes;
  const size_t field = active.find("index_pos=");
  ASSERT_NE(field, std::string::npos);
  std::memset(active.data() + field + 10, 0, 8);
  EXPECT_EQ(ExpectFolderPrefix(Write("active.bag", active), &stopped), static_cast<size_t>(kDamageFrames));
  EXPECT_THAT(stopped, ::testing::HasSubstr("never closed"));
  EXPECT_THAT(stopped, ::testing::HasSubstr("in file order"));

  // the second chunk's uncompressed size corrupt: the messages before it
  std::string corrupt = bytes;
  const size_t second_chunk = corrupt.find("compression=", corrupt.find("compression=") + 1);
  const size_t size_field = corrupt.find("size=", second_chunk);  // fields are sorted: compression, op, size
  ASSERT_NE(size_field, std::string::npos);
  std::memset(corrupt.data() + size_field + 5, 0xff, 4);
  const std::string corrupt_bag = Write("corrupt.bag", corrupt);
  const size_t frames = ExpectFolderPrefix(corrupt_bag, &stopped);
  EXPECT_GE(frames, 1u);
  EXPECT_LT(frames, static_cast<size_t>(kDamageFrames));
  EXPECT_THAT(stopped, ::testing::HasSubstr("claims 4294967295 bytes uncompressed"));

  // nothing intact: an error that says why
  for (const size_t keep : {size_t{20}, size_t{200}}) {
    try {
      ReadBagInfo(Write("cut.bag", bytes.substr(0, keep)));
      ADD_FAILURE() << "no error for a bag cut to " << keep << " bytes";
    } catch (const InputError& e) {
      EXPECT_THAT(e.what(), ::testing::HasSubstr("no intact message")) << e.what();
      EXPECT_THAT(e.what(), ::testing::HasSubstr("cut short")) << e.what();
    }
  }
  // a record length that claims more than the file holds: named, before rosbag_storage
  // allocates what the length says
  std::string huge = bytes;
  const uint32_t length = 0xfffffff0u;  // the first record's header length
  std::memcpy(huge.data() + 13, &length, 4);
  try {
    BagImageSource(Write("huge.bag", huge), "/camera/color/image_raw");
    ADD_FAILURE() << "no error for a 4 GB header length";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("record 0 at byte 13 claims a 4294967280-byte header"));
  }
}

INSTANTIATE_TEST_SUITE_P(Compression, DamagedBag, ::testing::Values("none", "bz2", "lz4"),
                         [](const auto& p) { return p.param; });

}  // namespace
}  // namespace mhslam::slam
