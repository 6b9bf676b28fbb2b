// Rendered frames against known truth: the true marker corners projected by the camera
// model match OpenCV's ArUco detections; markers are detected with the sensor model on;
// IPPE recovers the true marker pose; rendering is deterministic, the same on every
// machine with AVX2.
#include <opencv2/aruco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "core/aruco_dictionary.h"
#include "synth/motion.h"
#include "synth/renderer.h"
#include "synth/scene_io.h"
#include "tests/testing.h"

namespace mhslam::synth {
namespace {

struct Detection {
  int id;
  std::array<cv::Point2f, 4> corners;
};

std::vector<Detection> Detect(const cv::Mat& image, const std::string& dictionary) {
  const auto info = FindArucoDictionary(dictionary);
  const auto dict = cv::aruco::getPredefinedDictionary(static_cast<cv::aruco::PREDEFINED_DICTIONARY_NAME>(info->cv_id));
  auto params = cv::aruco::DetectorParameters::create();
  params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  cv::Mat grey;
  if (image.channels() == 3) cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY); else grey = image;
  cv::aruco::detectMarkers(grey, dict, corners, ids, params);
  std::vector<Detection> out;
  for (size_t i = 0; i < ids.size(); ++i) out.push_back({ids[i], {corners[i][0], corners[i][1], corners[i][2], corners[i][3]}});
  return out;
}

// The pinhole projection, through OpenCV's lens model when the camera has distortion.
Eigen::Vector2d Project(const CameraCalibration& k, const Pose3& T_w_c, const Eigen::Vector3d& p_w) {
  const Eigen::Vector3d p_c = T_w_c.inverse() * p_w;
  if (!k.HasDistortion()) return {k.fx * p_c.x() / p_c.z() + k.cx, k.fy * p_c.y() / p_c.z() + k.cy};
  const cv::Matx33d K(k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
  std::vector<cv::Point3d> in{{p_c.x(), p_c.y(), p_c.z()}};
  std::vector<cv::Point2d> out;
  cv::projectPoints(in, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, std::vector<double>(k.distortion.begin(), k.distortion.end()), out);
  return {out[0].x, out[0].y};
}

// Is the whole marker in view, facing the camera, unoccluded, and at least `min_side_px` large?
bool FullyVisible(const Scene& scene, const Renderer& renderer, const MarkerGeometry& m, const Pose3& T_w_c,
                  double min_side_px, double max_distance = 1e9, double max_angle_deg = 90.0) {
  const CameraCalibration& k = scene.camera.calibration;
  const Eigen::Vector3d cam = T_w_c.translation();
  const Eigen::Vector3d to_cam = cam - m.T_w_m.translation();
  if (to_cam.norm() > max_distance) return false;
  const double cos_angle = m.T_w_m.linear().col(2).dot(to_cam.normalized());
  if (cos_angle < std::cos(max_angle_deg * M_PI / 180.0)) return false;
  std::array<Eigen::Vector2d, 4> px;
  for (int i = 0; i < 4; ++i) {
    if ((T_w_c.inverse() * m.corners_w[i]).z() < 0.2) return false;
    px[i] = Project(k, T_w_c, m.corners_w[i]);
    if (px[i].x() < 8 || px[i].y() < 8 || px[i].x() > k.image_width - 9 || px[i].y() > k.image_height - 9) return false;
    const Eigen::Vector3d ray = m.corners_w[i] - cam;
    const auto hit = renderer.Cast(cam, ray, ray.norm() + 1.0);
    if (!hit || *hit < ray.norm() - 0.01) return false;
  }
  return (px[0] - px[1]).norm() >= min_side_px && (px[1] - px[2]).norm() >= min_side_px;
}

Scene LoadSmallScene() { return LoadScene(mhslam::testing::SourcePath("scenes/marker_wall_small.yaml")); }

// Corner RMS (px) of the fully visible markers' ArUco detections against their true
// projections, with noise, blur and the rolling shutter off.
void ExpectTrueCornersDetected(Scene scene) {
  scene.sensor.enabled = false;
  scene.sensor.motion_blur = false;
  scene.sensor.rolling_shutter = false;
  const SceneGeometry g = BuildGeometry(scene);
  const Motion motion(scene.trajectory);
  const Renderer renderer(scene, g);
  double sse = 0.0;
  int corners = 0, visible = 0, found = 0;
  for (int f = 0; f < 40; ++f) {
    const double t = motion.duration() * f / 40.0;
    const Pose3 T_w_c = motion.T_w_c(t);
    const cv::Mat image = renderer.RenderFrame(motion, t, f);
    const auto detections = Detect(image, scene.marker_options.dictionary);
    for (const MarkerGeometry& m : g.markers) {
      // 40 px a side = 5 px a cell: below that, cornerSubPix's default 11 x 11 px window
      // reaches the inner bits' corners (errors of 1-2 px on 20 px markers)
      if (!FullyVisible(scene, renderer, m, T_w_c, 40.0)) continue;
      ++visible;
      for (const Detection& d : detections) {
        if (d.id != m.id) continue;
        ++found;
        for (int i = 0; i < 4; ++i) {
          const Eigen::Vector2d truth = Project(scene.camera.calibration, T_w_c, m.corners_w[i]);
          sse += (truth - Eigen::Vector2d(d.corners[i].x, d.corners[i].y)).squaredNorm();
          ++corners;
        }
      }
    }
    // nothing detected that is not in the scene
    for (const Detection& d : detections) {
      EXPECT_TRUE(std::any_of(g.markers.begin(), g.markers.end(), [&](const MarkerGeometry& m) { return m.id == d.id; }));
    }
  }
  ASSERT_GT(visible, 40);
  EXPECT_GE(found, 0.9 * visible) << found << " of " << visible;
  const double rms = std::sqrt(sse / corners);
  std::printf("corner RMS %.3f px over %d corners; %d of %d fully visible markers detected\n", rms, corners, found, visible);
  EXPECT_LE(rms, 0.3) << "over " << corners << " corners";
}

TEST(SynthRender, TrueCornersMatchArucoDetectionsWithoutNoise) { ExpectTrueCornersDetected(LoadSmallScene()); }

// The same through a lens with radial and tangential distortion (k1 k2 p1 p2 k3): the
// renderer's rays follow the calibration's model, the way OpenCV projects.
TEST(SynthRender, TrueCornersMatchArucoDetectionsThroughLensDistortion) {
  Scene scene = LoadSmallScene();
  scene.camera.calibration.distortion = {-0.12, 0.06, 0.0008, -0.0006, 0.0};
  ExpectTrueCornersDetected(scene);
}

TEST(SynthRender, MarkersWithin3mAreDetectedWithTheSensorModelOn) {
  const Scene scene = LoadSmallScene();  // default sensor model, motion blur, rolling shutter
  const SceneGeometry g = BuildGeometry(scene);
  const Motion motion(scene.trajectory);
  const Renderer renderer(scene, g);
  int visible = 0, found = 0;
  for (int f = 0; f < 60; ++f) {
    const double t = motion.duration() * f / 60.0;
    const Pose3 T_w_c = motion.T_w_c(t);
    const cv::Mat image = renderer.RenderFrame(motion, t, f);
    const auto detections = Detect(image, scene.marker_options.dictionary);
    for (const MarkerGeometry& m : g.markers) {
      if (!FullyVisible(scene, renderer, m, T_w_c, 0.0, 3.0, 60.0)) continue;
      ++visible;
      found += std::any_of(detections.begin(), detections.end(), [&](const Detection& d) { return d.id == m.id; });
    }
  }
  ASSERT_GT(visible, 40);
  std::printf("detected %d of %d marker views within 3 m and 60 degrees\n", found, visible);
  EXPECT_GE(found, 0.95 * visible) << found << " of " << visible;
}

const char* kOneMarker = R"(name: one_marker
spaces:
  - {id: room, min: [0, 0], max: [4, 3]}
markers:
  list:
    - {id: 42, wall: room/north, along: 2.0, height: 1.5}
trajectory:
  heading: hold
  hold_heading_deg: 90
  mount_height: 1.5
  mount_forward: 0.0
  trot_amplitude: 0
  trot_roll_deg: 0
  trot_pitch_deg: 0
  waypoints:
    - [2.0, 1.95]
)";

TEST(SynthRender, IppeRecoversTheTrueMarkerPoseAt1m) {
  // Oblique views: seen frontally a marker's tilt is ill-conditioned (measured here: 2.1
  // degrees at 0, from corner errors of ~0.15 px), which is why UcoSLAM keeps both IPPE
  // solutions and trusts one alone only at a high error ratio.
  for (double yaw_deg : {20.0, 35.0, -30.0}) {
    SCOPED_TRACE(yaw_deg);
    Scene scene = ParseScene(kOneMarker, "one_marker.yaml");
    // orbit the marker (on the north wall, normal -y) at 1 m, facing it
    const double yaw = yaw_deg * M_PI / 180.0;
    const Eigen::Vector2d centre(2.0, 3.0 - kWallHalfThickness);
    scene.trajectory.waypoints[0].xy = centre + Eigen::Vector2d(std::sin(yaw), -std::cos(yaw));
    scene.trajectory.hold_heading_deg = 90.0 + yaw_deg;
    const SceneGeometry g = BuildGeometry(scene);
    const Motion motion(scene.trajectory);
    const Renderer renderer(scene, g);
    const cv::Mat image = renderer.RenderFrame(motion, 0.0, 0);
    const auto detections = Detect(image, scene.marker_options.dictionary);
    ASSERT_EQ(detections.size(), 1u);
    const auto obj = MarkerCornersInMarker(0.17);
    std::vector<cv::Point3f> object;
    for (const auto& p : obj) object.emplace_back(p.x(), p.y(), p.z());
    const CameraCalibration& k = scene.camera.calibration;
    const cv::Matx33d K(k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
    cv::Vec3d rvec, tvec;
    ASSERT_TRUE(cv::solvePnP(object, std::vector<cv::Point2f>(detections[0].corners.begin(), detections[0].corners.end()), K,
                             cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_IPPE_SQUARE));
    cv::Matx33d R;
    cv::Rodrigues(rvec, R);
    const Pose3 T_c_m_true = motion.T_w_c(0.0).inverse() * g.markers[0].T_w_m;
    EXPECT_NEAR(T_c_m_true.translation().norm(), 1.0, 1e-3);
    const Eigen::Vector3d t_est(tvec[0], tvec[1], tvec[2]);
    Eigen::Matrix3d R_est;
    for (int r = 0; r < 3; ++r) for (int c = 0; c < 3; ++c) R_est(r, c) = R(r, c);
    EXPECT_LT((t_est - T_c_m_true.translation()).norm(), 0.01);
    EXPECT_LT(RotationAngle(R_est.transpose() * T_c_m_true.linear()) * 180.0 / M_PI, 1.0);
  }
}

TEST(SynthRender, DeterministicForASeedAndAnyThreadCount) {
  Scene scene = LoadSmallScene();
  const SceneGeometry g = BuildGeometry(scene);
  const Motion motion(scene.trajectory);
  scene.render.threads = 2;
  const cv::Mat a = Renderer(scene, g).RenderFrame(motion, 3.0, 7);
  scene.render.threads = 1;
  const cv::Mat b = Renderer(scene, g).RenderFrame(motion, 3.0, 7);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  scene.render.seed = 2;
  const cv::Mat c = Renderer(scene, g).RenderFrame(motion, 3.0, 7);
  EXPECT_GT(cv::norm(a, c, cv::NORM_L1), 0.0);
  EXPECT_LT(cv::norm(a, c, cv::NORM_L1) / a.total(), 10.0);  // only the noise differs
}

// The frame's bytes, FNV-1a.
uint64_t Fingerprint(const cv::Mat& image) {
  uint64_t h = 1469598103934665603ULL;
  for (int y = 0; y < image.rows; ++y) {
    const uint8_t* row = image.ptr<uint8_t>(y);
    for (size_t i = 0; i < image.cols * image.elemSize(); ++i) h = (h ^ row[i]) * 1099511628211ULL;
  }
  return h;
}

// The same frame on every machine: Embree's kernels are held at AVX2 (TraceIsa()), so
// a CPU with AVX-512 renders what one with only AVX2 does. An AVX-512 machine that let
// Embree pick its kernels rendered other frames, and the ci suite's figures moved with
// them. A deliberate change of the renderer's output changes the fingerprint: record
// the new one here.
TEST(SynthRender, SameFramesOnEveryMachineWithAvx2) {
  if (std::string(TraceIsa()) != "avx2") GTEST_SKIP() << "this CPU lacks AVX2: Embree runs its " << TraceIsa() << " kernels";
  Scene scene = LoadScene(mhslam::testing::SourcePath("scenes/corridor_small.yaml"));
  scene.render.spp = 4;
  const SceneGeometry g = BuildGeometry(scene);
  const Motion motion(scene.trajectory);
  const cv::Mat a = Renderer(scene, g).RenderFrame(motion, 1.0, 30);
  EXPECT_EQ(Fingerprint(a), 0x1c4f2f1deef02f92ULL) << std::hex << "fingerprint 0x" << Fingerprint(a);
}

}  // namespace
}  // namespace mhslam::synth
