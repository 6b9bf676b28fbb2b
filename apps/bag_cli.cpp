#include "apps/bag_cli.h"

#include <cstdio>
#include <memory>

#include "core/trajectory_io.h"
#include "slam/bag_source.h"

namespace mhslam::apps {

void AddBagCommands(CLI::App& app) {
  CLI::App* bag = app.add_subcommand("bag", "inspect ROS1 bags (no ROS install needed)");
  bag->require_subcommand(1);
  auto path = std::make_shared<std::string>();
  CLI::App* info = bag->add_subcommand("info", "topics, types, counts, rates and the camera found");
  info->add_option("BAG", *path, "ROS1 bag")->required();
  info->callback([path] {
    const slam::BagInfo b = slam::ReadBagInfo(*path);
    if (!b.stopped.empty()) std::fprintf(stderr, "warning: %s\n", b.stopped.c_str());
    std::printf("%-40s %-32s %8s %9s\n", "topic", "type", "messages", "rate (Hz)");
    for (const slam::BagTopic& t : b.topics) {
      std::printf("%-40s %-32s %8zu %9.2f\n", t.name.c_str(), t.type.c_str(), t.count, t.RateHz());
    }
    if (b.calibration) {
      const CameraCalibration& k = *b.calibration;
      std::printf("camera (%s): %dx%d, fx %.3f fy %.3f cx %.3f cy %.3f, %s [%g %g %g %g %g]\n",
                  b.camera_info_topic->c_str(), k.image_width, k.image_height, k.fx, k.fy, k.cx, k.cy,
                  b.distortion_model.c_str(), k.distortion[0], k.distortion[1], k.distortion[2], k.distortion[3],
                  k.distortion[4]);
    } else {
      std::printf("camera: no sensor_msgs/CameraInfo in the bag (give --calib FILE to run)\n");
    }
  });

  struct PosesArgs {
    std::string bag, topic, out;
  };
  auto poses = std::make_shared<PosesArgs>();
  CLI::App* poses_cmd = bag->add_subcommand("poses", "export a pose topic (PoseStamped, Odometry) as a TUM trajectory");
  poses_cmd->add_option("BAG", poses->bag, "ROS1 bag")->required();
  poses_cmd->add_option("--topic", poses->topic, "pose topic, e.g. /ground_truth/pose")->required();
  poses_cmd->add_option("-o,--output", poses->out, "TUM file to write")->required();
  poses_cmd->callback([poses] {
    std::string warning;
    const Trajectory traj = slam::ReadBagPoses(poses->bag, poses->topic, &warning);
    if (!warning.empty()) std::fprintf(stderr, "warning: %s\n", warning.c_str());
    WriteTrajectory(poses->out, traj, TrajectoryFormat::kTum);
    std::fprintf(stderr, "bag poses: %zu poses from %s to %s\n", traj.size(), poses->topic.c_str(), poses->out.c_str());
  });
}

}  // namespace mhslam::apps
