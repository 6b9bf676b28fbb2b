// `mhslam render --bag`: the bag holds the same frames, calibration and ground truth
// as the folder, on the D435 topics, readable with rosbag_storage.
#include <geometry_msgs/PoseStamped.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>

#include <opencv2/imgcodecs.hpp>

#include "core/calibration.h"
#include "core/trajectory_io.h"
#include "tests/testing_synth.h"

namespace mhslam::synth {
namespace {

TEST(SynthBag, SameFramesCalibrationAndTruthAsTheFolder) {
  testing::TempDir tmp;
  const std::string out = testing::RenderSmallSequence(tmp, 4, true);

  const Trajectory gt = ReadTrajectory(out + "/groundtruth.txt");
  const CameraCalibration calib = ReadCalibration(out + "/camera.yaml");
  rosbag::Bag bag(out + "/sequence.bag", rosbag::bagmode::Read);
  int images = 0, infos = 0, poses = 0;
  for (const rosbag::MessageInstance& m : rosbag::View(bag)) {
    if (auto img = m.instantiate<sensor_msgs::Image>()) {
      ASSERT_EQ(m.getTopic(), "/camera/color/image_raw");
      EXPECT_EQ(img->encoding, "rgb8");
      EXPECT_NEAR(img->header.stamp.toSec(), gt.stamps[images], 1e-6);
      char name[64];
      std::snprintf(name, sizeof(name), "/images/%06d.png", images);
      const cv::Mat png = cv::imread(out + name, cv::IMREAD_COLOR);  // BGR
      ASSERT_EQ(png.cols, static_cast<int>(img->width));
      for (int i = 0; i < 3000; i += 37) {  // spot-check pixels: rgb8 vs BGR
        const int x = i % png.cols, y = (i * 7) % png.rows;
        const cv::Vec3b bgr = png.at<cv::Vec3b>(y, x);
        const uint8_t* rgb = &img->data[static_cast<size_t>(y) * img->step + 3 * x];
        EXPECT_EQ(rgb[0], bgr[2]);
        EXPECT_EQ(rgb[2], bgr[0]);
      }
      ++images;
    } else if (auto info = m.instantiate<sensor_msgs::CameraInfo>()) {
      EXPECT_EQ(m.getTopic(), "/camera/color/camera_info");
      EXPECT_EQ(info->distortion_model, "plumb_bob");
      EXPECT_DOUBLE_EQ(info->K[0], calib.fx);
      EXPECT_DOUBLE_EQ(info->K[5], calib.cy);
      ++infos;
    } else if (auto pose = m.instantiate<geometry_msgs::PoseStamped>()) {
      EXPECT_EQ(m.getTopic(), "/ground_truth/pose");
      EXPECT_NEAR(pose->pose.position.x, gt.positions[poses].x(), 1e-12);
      ++poses;
    }
  }
  EXPECT_EQ(images, 4);
  EXPECT_EQ(infos, 4);
  EXPECT_EQ(poses, 4);
}

}  // namespace
}  // namespace mhslam::synth
