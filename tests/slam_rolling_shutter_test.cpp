// Rolling-shutter compensation, closed on rendered truth: a camera turning on the spot
// in front of a wall of markers, rendered with a row-timed readout; the compensated
// marker corners must be where the centre row's instant (the frame's stamp) sees them.
#include <algorithm>
#include <functional>
#include <random>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "slam/marker_detector.h"
#include "slam/rolling_shutter.h"
#include "slam/se3.h"
#include "synth/motion.h"
#include "synth/renderer.h"
#include "synth/scene_io.h"
#include "tests/testing.h"

namespace mhslam::slam {
namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

TEST(RollingShutter, AngularRateIsTheFrameRotationOverItsTime) {
  const Eigen::Vector3d w(0.1, -0.7, 0.05);  // rad/s
  const double dt = 1.0 / 15.0;
  EXPECT_LT((CameraAngularRate(ExpSO3(dt * w), dt) - w).norm(), 1e-12);
  EXPECT_TRUE(CameraAngularRate(ExpSO3(dt * w), 0.0).isZero());
  // The centre row is the stamp's instant: nothing moves there, whatever the rate.
  CameraCalibration k;
  const PinholeCamera cam(k);
  const Eigen::Vector2d centre(100.0, 0.5 * (k.image_height - 1));
  EXPECT_LT((CompensateRollingShutter(cam, 4e-5, w, centre) - centre).norm(), 1e-12);
}

// A turn's rate is kept (the smaller of two steps), scatter that flips sign is not.
TEST(RollingShutter, TurnRateKeepsWhatTwoFrameStepsAgreeOn) {
  const Eigen::Vector3d turn = TurnRate({0.02, -0.60, 0.01}, {-0.03, -0.70, 0.02});
  EXPECT_DOUBLE_EQ(turn.x(), 0.0);    // flipped: noise
  EXPECT_DOUBLE_EQ(turn.y(), -0.60);  // the turn, at the slower of the two steps
  EXPECT_DOUBLE_EQ(turn.z(), 0.01);
  EXPECT_TRUE(TurnRate(Eigen::Vector3d::Zero(), {0.3, 0.3, 0.3}).isZero());  // one step: not yet
}

TEST(RollingShutter, CompensatedMarkerCornersAreWhereTheStampsInstantSeesThem) {
  using namespace mhslam::synth;
  Scene scene = ParseScene(R"(name: turn
materials:
  - {name: m, family: plaster, color: [0.70, 0.70, 0.67], seed: 7}
spaces:
  - {id: room, min: [0, 0], max: [6, 4], height: 2.7, materials: {walls: m}}
markers:
  list:
    - {id: 1, wall: room/north, along: 1.8, height: 0.55}
    - {id: 2, wall: room/north, along: 2.6, height: 1.05}
    - {id: 3, wall: room/north, along: 3.4, height: 1.55}
    - {id: 4, wall: room/north, along: 4.2, height: 0.75}
    - {id: 5, wall: room/north, along: 3.0, height: 0.30}
    - {id: 6, wall: room/north, along: 2.2, height: 1.85}
camera:
  exposure_s: 0.008
  readout_s: 0.03
sensor:
  enabled: false
  motion_blur: false
trajectory:
  mount_height: 1.1
  mount_forward: 0.0
  mount_pitch_deg: 0
  trot_amplitude: 0
  yaw_rate_deg: 60
  waypoints:
    - [3.0, 1.2]
    - [3.0, 1.5]
    - {turn_deg: 40}
    - {turn_deg: -40}
)", "turn.yaml");
  scene.render.spp = 4;
  const SceneGeometry g = BuildGeometry(scene);
  const Motion motion(scene.trajectory);
  const Renderer renderer(scene, g);
  const CameraCalibration& k = scene.camera.calibration;
  ASSERT_TRUE(k.rolling_shutter_line_s.has_value());
  const PinholeCamera cam(k);
  const MarkerDetector detector(MarkerDetectorOptions{}, k);
  std::vector<double> raw, compensated;
  double fastest = 0.0;
  for (int f = 0; f < 40; ++f) {
    const double t = motion.duration() * (0.3 + 0.6 * f / 40.0);
    // The motion model's rotation over the frame before (as tracking would have it).
    const double dt = 1.0 / 15.0;
    const Pose3 T_c_w = motion.T_w_c(t).inverse();
    const Eigen::Matrix3d R_vel = T_c_w.linear() * motion.T_w_c(t - dt).linear();
    const Eigen::Vector3d w = CameraAngularRate(R_vel, dt);
    fastest = std::max(fastest, w.norm());
    cv::Mat grey;
    cv::cvtColor(renderer.RenderFrame(motion, t, static_cast<uint64_t>(f)), grey, cv::COLOR_BGR2GRAY);
    FrameFeatures features;
    features.markers = detector.Detect(grey);
    const FrameFeatures before = features;
    CompensateRollingShutter(cam, *k.rolling_shutter_line_s, w, &features);
    for (size_t i = 0; i < features.markers.size(); ++i) {
      const MarkerObservation& m = features.markers[i];
      const auto truth = std::find_if(g.markers.begin(), g.markers.end(), [&](const MarkerGeometry& x) { return x.id == m.id; });
      ASSERT_NE(truth, g.markers.end());
      if (m.side_px < 30 || w.norm() < 0.3) continue;  // turning: at least 17 deg/s
      for (int c = 0; c < 4; ++c) {
        const Eigen::Vector2d at_stamp = cam.Project(T_c_w * truth->corners_w[static_cast<size_t>(c)]);
        raw.push_back((before.markers[i].corners_undistorted[static_cast<size_t>(c)] - at_stamp).norm());
        compensated.push_back((m.corners_undistorted[static_cast<size_t>(c)] - at_stamp).norm());
      }
    }
  }
  std::printf("%zu corners, fastest turn %.1f deg/s: median error %.3f px as read out, %.3f px compensated\n",
              raw.size(), fastest * 180.0 / M_PI, Median(raw), Median(compensated));
  ASSERT_GT(raw.size(), 40u);
  EXPECT_GT(Median(raw), 1.5);           // the shear is there ...
  // ... and gone, to the corner detection's accuracy: 0.36 px at the rate of the frame
  // before (turns accelerate), 0.29 px at the instantaneous one
  EXPECT_LT(Median(compensated), 0.5);
}


// Where a row-timed camera sees a world point: the row v whose instant's pose projects
// the point onto row v (a fixed point: the row moves by a pixel or two a frame).
Eigen::Vector2d ReadOut(const PinholeCamera& cam, double line_s, const std::function<Pose3(double)>& T_c_w, double t,
                        const Eigen::Vector3d& X) {
  Eigen::Vector2d px = cam.Project(T_c_w(t) * X);
  for (int it = 0; it < 8; ++it) px = cam.Project(T_c_w(t + (px.y() - 0.5 * (cam.height - 1)) * line_s) * X);
  return px;
}

// The image-motion compensation against exact geometry: the scenes' rig (a camera 0.3 m
// ahead of the turning axis, walking 0.6 m/s and turning 40 deg/s) in front of points
// 1-6 m away, read out over 20 ms. A keypoint with a partner in the previous frame is
// moved by its own flow, which carries the translation at its own depth; one without
// takes the fitted field's.
TEST(RollingShutter, ImageMotionPutsKeypointsWhereTheStampsInstantSeesThem) {
  CameraCalibration k;
  const PinholeCamera cam(k);
  const double line_s = 0.02 / (k.image_height - 1), dt = 1.0 / 30.0, t = 1.0;
  const double yaw_rate = 40.0 * M_PI / 180.0;
  const std::function<Pose3(double)> T_c_w = [&](double s) {
    Pose3 T_w_c = Pose3::Identity();
    T_w_c.linear() = ExpSO3(Eigen::Vector3d(0.0, yaw_rate * s, 0.0));
    const Eigen::Vector3d pivot(0.0, 0.0, 0.6 * s);
    T_w_c.translation() = pivot + T_w_c.linear() * Eigen::Vector3d(0.0, 0.0, 0.3);
    return Pose3(T_w_c.inverse());
  };
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(20.0, k.image_width - 20.0), v(20.0, k.image_height - 20.0), z(1.0, 6.0);
  std::vector<Eigen::Vector2d> px, flow, px_free;
  std::vector<double> raw_err, own_err, field_err;
  std::vector<Eigen::Vector2d> free_truth;
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector3d X = T_c_w(t).inverse() * (cam.Bearing({u(rng), v(rng)}) * z(rng));
    const Eigen::Vector2d now = ReadOut(cam, line_s, T_c_w, t, X), before = ReadOut(cam, line_s, T_c_w, t - dt, X);
    const Eigen::Vector2d at_stamp = cam.Project(T_c_w(t) * X);
    raw_err.push_back((now - at_stamp).norm());
    if (i % 3 == 0) {  // no partner: the field's flow
      px_free.push_back(now);
      free_truth.push_back(at_stamp);
      continue;
    }
    px.push_back(now);
    flow.push_back((now - before) / dt);
    own_err.push_back((CompensateByFlow(cam, line_s, now, flow.back()) - at_stamp).norm());
  }
  MotionField field;
  ASSERT_TRUE(FitMotionField(cam, px, flow, 60.0, &field));
  // the fitted rotation is the camera's (camera y is the turning axis; rotating
  // coordinates the other way)
  EXPECT_NEAR(field[1], yaw_rate, 0.1 * yaw_rate);
  for (size_t i = 0; i < px_free.size(); ++i) {
    field_err.push_back((CompensateByFlow(cam, line_s, px_free[i], MotionFieldFlow(cam, field, px_free[i])) - free_truth[i]).norm());
  }
  std::printf("%zu keypoints: median %.3f px from the stamp's view as read out, %.3f px by their own flow, "
              "%.3f px by the field's\n",
              raw_err.size(), Median(raw_err), Median(own_err), Median(field_err));
  EXPECT_GT(Median(raw_err), 1.5);  // up to 4 px at the top and bottom rows
  EXPECT_LT(Median(own_err), 0.1);
  EXPECT_LT(Median(field_err), 0.3);
  // too few flows, or all in one spot: no field
  EXPECT_FALSE(FitMotionField(cam, {px.begin(), px.begin() + 5}, {flow.begin(), flow.begin() + 5}, 60.0, &field));
  EXPECT_FALSE(FitMotionField(cam, std::vector<Eigen::Vector2d>(20, px[0]), std::vector<Eigen::Vector2d>(20, flow[0]),
                              60.0, &field));
}

}  // namespace
}  // namespace mhslam::slam
