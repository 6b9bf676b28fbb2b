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
  // Cut short, or a record length that claims more than the file holds: a named error
  // before rosbag_storage allocates what the length says.
  const std::string bytes = ReadFile(out + "/sequence.bag");
  for (const size_t keep : {bytes.size() / 2, bytes.size() - 3, size_t{20}}) {
    try {
      ReadBagInfo(tmp.Write("cut.bag", bytes.substr(0, keep)));
      ADD_FAILURE() << "no error for a bag cut to " << keep << " bytes";
    } catch (const InputError& e) {
      EXPECT_THAT(e.what(), ::testing::AnyOf(::testing::HasSubstr("cut short"), ::testing::HasSubstr("corrupt"))) << e.what();
    }
  }
  std::string huge = bytes;
  const uint32_t length = 0xfffffff0u;  // the first record's header length
  std::memcpy(huge.data() + 13, &length, 4);
  try {
    BagImageSource(tmp.Write("huge.bag", huge), "/camera/color/image_raw");
    ADD_FAILURE() << "no error for a 4 GB header length";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("record 0 at byte 13 claims a 4294967280-byte header"));
  }
}

}  // namespace
}  // namespace mhslam::slam
