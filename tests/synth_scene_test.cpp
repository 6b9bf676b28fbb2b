// Scene files: every scene in scenes/ loads and validates; bad scenes get errors that
// name the file, line and column and say what is wrong.
#include <filesystem>

#include "core/error.h"
#include <map>
#include <random>

#include <opencv2/imgproc.hpp>

#include "synth/motion.h"
#include "synth/renderer.h"
#include "synth/scene_io.h"
#include "synth/texture.h"
#include "tests/testing.h"

namespace mhslam::synth {
namespace {

using ::testing::HasSubstr;

const char* kRoom = R"(name: test_room
spaces:
  - id: room
    min: [0, 0]
    max: [4, 3]
    doors:
      - {wall: east, along: 1.5, width: 0.9}
  - id: hall
    min: [4, 0]
    max: [8, 3]
markers:
  list:
    - {id: 5, wall: room/north, along: 2.0, height: 1.5}
    - {id: 6, wall: room/west, along: 1.5, height: 1.5}
rooms:
  - {id: 1, name: room, kind: room, walls: [room/north, room/south, room/west, room/east]}
trajectory:
  waypoints:
    - [1.0, 1.5]
    - [3.0, 1.5]
)";

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const size_t pos = s.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) s.replace(pos, from.size(), to);
  return s;
}

void ExpectSceneError(const std::string& text, const std::string& what, int line = -1) {
  try {
    ParseScene(text, "bad.yaml");
    ADD_FAILURE() << "no error; expected: " << what;
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("bad.yaml")) << e.what();
    EXPECT_THAT(e.what(), HasSubstr(what)) << e.what();
    if (line >= 0) {
      EXPECT_EQ(e.line(), line) << e.what();
    }
  }
}

TEST(Scenes, EveryShippedSceneLoads) {
  int count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(mhslam::testing::SourcePath("scenes"))) {
    if (entry.path().extension() != ".yaml") continue;
    SCOPED_TRACE(entry.path().string());
    const Scene scene = LoadScene(entry.path().string());
    EXPECT_FALSE(scene.spaces.empty());
    EXPECT_GT(Motion(scene.trajectory).duration(), 1.0);
    ++count;
  }
  EXPECT_GE(count, 1);
}

TEST(Scenes, GeometryOfAValidScene) {
  const Scene scene = ParseScene(kRoom, "room.yaml");
  const SceneGeometry g = BuildGeometry(scene);
  const WallGeometry* north = g.FindWall("room/north");
  ASSERT_NE(north, nullptr);
  // the surface stands half a wall thickness inside the plan line y = 3
  EXPECT_NEAR(north->normal.dot(Eigen::Vector3d(1, 3 - kWallHalfThickness, 1)) + north->d, 0.0, 1e-12);
  EXPECT_EQ(north->normal, Eigen::Vector3d(0, -1, 0));
  // the door is cut into room/east and into the facing hall/west
  EXPECT_EQ(g.FindWall("room/east")->openings.size(), 1u);
  EXPECT_EQ(g.FindWall("hall/west")->openings.size(), 1u);
  EXPECT_EQ(g.FindWall("room/east")->SolidRects().size(), 3u);  // left, right, lintel
  // marker frame: z = wall normal, y = up, x right as seen from the front
  ASSERT_EQ(g.markers.size(), 2u);
  const MarkerGeometry& m = g.markers[0];
  EXPECT_THAT(m.T_w_m.linear().col(2), testing::IsNearMatrix(Eigen::Vector3d(0, -1, 0), 1e-12));
  EXPECT_THAT(m.T_w_m.linear().col(1), testing::IsNearMatrix(Eigen::Vector3d(0, 0, 1), 1e-12));
  EXPECT_NEAR(m.T_w_m.linear().determinant(), 1.0, 1e-12);
  // ArUco corner order: top-left first; seen from inside, looking north, left is -x
  EXPECT_LT(m.corners_w[0].x(), m.corners_w[1].x());
  EXPECT_GT(m.corners_w[0].z(), m.corners_w[3].z());
  // four-wall room centre (eq. 5): the box centre, at the markers' mean height
  ASSERT_EQ(g.rooms.size(), 1u);
  const double height = 0.5 * (g.markers[0].T_w_m.translation().z() + g.markers[1].T_w_m.translation().z());
  EXPECT_THAT(g.rooms[0].centre, testing::IsNearMatrix(Eigen::Vector3d(2.0, 1.5, height), 1e-12));
  EXPECT_EQ(g.rooms[0].markers.size(), 2u);
}

TEST(Scenes, SurfaceAtNamesFloorCeilingWallsAndMarkers) {
  const Scene scene = ParseScene(kRoom, "room.yaml");
  const SceneGeometry g = BuildGeometry(scene);
  const double inner = 3.0 - kWallHalfThickness;  // the north wall's surface
  EXPECT_EQ(SurfaceAt(scene, g, Eigen::Vector3d(1.0, 1.0, 0.0)), "floor");
  EXPECT_EQ(SurfaceAt(scene, g, Eigen::Vector3d(1.0, 1.0, scene.spaces[0].height)), "ceiling");
  EXPECT_EQ(SurfaceAt(scene, g, Eigen::Vector3d(1.0, inner, 1.0)), "wall plaster");
  EXPECT_EQ(SurfaceAt(scene, g, g.markers[0].T_w_m.translation()), "marker");
  // beside the marker, outside its margin
  EXPECT_EQ(SurfaceAt(scene, g, g.markers[0].T_w_m * Eigen::Vector3d(0.2, 0.0, 0.0)), "wall plaster");
  // in mid-air, and in the east wall's door
  EXPECT_EQ(SurfaceAt(scene, g, Eigen::Vector3d(1.0, 1.0, 1.0)), "");
  EXPECT_EQ(SurfaceAt(scene, g, Eigen::Vector3d(4.0 - kWallHalfThickness, 1.5, 1.0)), "");
}

TEST(Scenes, CorridorCentreFollowsTheMarkers) {
  const std::string text = Replace(kRoom, "  - {id: 1, name: room, kind: room, walls: [room/north, room/south, room/west, room/east]}",
                                   "  - {id: 1, name: c, kind: corridor, walls: [room/north, room/south]}");
  const SceneGeometry g = BuildGeometry(ParseScene(text, "c.yaml"));
  // mid-plane y = 1.5; along the corridor and in height: the (one) marker's centre
  EXPECT_NEAR(g.rooms[0].centre.y(), 1.5, 1e-12);
  EXPECT_NEAR(g.rooms[0].centre.x(), 2.0, 1e-12);
  EXPECT_NEAR(g.rooms[0].centre.z(), 1.5, 1e-12);
}

TEST(Scenes, BadScenesNameFileLineAndWhat) {
  ExpectSceneError(Replace(kRoom, "    max: [4, 3]\n    doors", "    max: [4, 3]\n    hieght: 2\n    doors"),
                   "column 5: spaces[0].hieght: unknown key (did you mean 'height'?)", 6);
  ExpectSceneError(Replace(kRoom, "along: 2.0, height: 1.5", "along: 3.98, height: 1.5"), "off its wall");
  ExpectSceneError(Replace(kRoom, "{id: 6,", "{id: 5,"), "duplicate marker id");
  ExpectSceneError(Replace(kRoom, "{id: 6,", "{id: 600,"), "outside DICT_APRILTAG_36h11");
  ExpectSceneError(Replace(kRoom, "along: 2.0, height: 1.5", "along: 2.1, height: 1.5}\n    - {id: 7, wall: room/north, along: 2.2, height: 1.5"),
                   "overlaps marker");
  ExpectSceneError(Replace(kRoom, "    - [3.0, 1.5]", "    - [6.0, 2.8]"), "goes through the wall");
  ExpectSceneError(Replace(kRoom, "trajectory:\n", "trajectory:\n  mount_height: 3.0\n"), "leaves the free space");
  ExpectSceneError(Replace(kRoom, "    max: [4, 3]", "    max: [-4, 3]"), "max must exceed min");
  ExpectSceneError(Replace(kRoom, "name: test_room", "name: test_room\ncamera: {fps: 0}"), "fps must be positive");
  ExpectSceneError(Replace(kRoom, "    min: [0, 0]", "    min: [0, zero]"), "expected a number", 4);
  ExpectSceneError(Replace(kRoom, "    min: [0, 0]", "    min: [0, 0"), "not valid YAML");
  ExpectSceneError(Replace(kRoom, "wall: room/west", "wall: room/up"), "unknown wall 'room/up'");
  ExpectSceneError(Replace(kRoom, "kind: room, walls: [room/north, room/south, room/west, room/east]", "kind: room, walls: [room/north, room/south]"),
                   "four walls");
  ExpectSceneError(Replace(kRoom, "name: test_room", "name: test_room\nmarkers_x: 1"), "unknown key");
}

// The semantic checks name the line of the list item or block they are about.
TEST(Scenes, SemanticErrorsNameTheLineOfTheirItem) {
  ExpectSceneError(Replace(kRoom, "along: 2.0, height: 1.5", "along: 3.98, height: 1.5"), "marker 5: off its wall", 13);
  ExpectSceneError(Replace(kRoom, "{id: 6,", "{id: 5,"), "duplicate marker id", 14);
  ExpectSceneError(Replace(kRoom, "kind: room, walls: [room/north, room/south, room/west, room/east]", "kind: room, walls: [room/north, room/south]"),
                   "four walls", 16);
  ExpectSceneError(Replace(kRoom, "{wall: east, along: 1.5, width: 0.9}", "{wall: east, along: 2.9, width: 0.9}"),
                   "is off its east wall", 7);
  ExpectSceneError(Replace(kRoom, "  - id: hall", "  - id: room"), "duplicate space id", 8);
  ExpectSceneError(Replace(kRoom, "    - [3.0, 1.5]", "    - {turn_deg: 90, pause_s: 1}"), "waypoint 2 must have exactly one", 20);
  // options blocks: the block's line
  ExpectSceneError(Replace(kRoom, "trajectory:\n", "lidar:\n  channels: 0\ntrajectory:\n"), "lidar: channels must be in 1..256", 17);
  ExpectSceneError(Replace(kRoom, "trajectory:\n", "lidar: {dropout: 1.5}\ntrajectory:\n"), "lidar: dropout must be in [0, 1)", 17);
  ExpectSceneError(Replace(kRoom, "trajectory:\n", "lidar: {range_noise: -0.5}\ntrajectory:\n"), "range_noise", 17);
  ExpectSceneError(Replace(kRoom, "trajectory:\n", "lighting: {ambient: -1}\ntrajectory:\n"), "lighting: ambient", 17);
  ExpectSceneError(Replace(kRoom, "trajectory:\n", "lighting:\n  fixture_spacing: -2\ntrajectory:\n"), "fixture_spacing", 17);
}

// A camera may not sit in a wall (the room's south wall surface is 5 cm inside its plan
// line y = 0) nor touch the floor or the ceiling, though its path crosses no surface.
TEST(Scenes, ACameraInsideGeometryIsAnError) {
  const std::string along_wall = Replace(Replace(kRoom, "    - [1.0, 1.5]", "    - [0.5, 0.03]"), "    - [3.0, 1.5]", "    - [3.0, 0.03]");
  ExpectSceneError(Replace(along_wall, "trajectory:\n", "trajectory:\n  mount_forward: 0\n"),
                   "camera inside geometry: closer than 5 cm to the wall 'room/south'", 17);
  ExpectSceneError(Replace(kRoom, "trajectory:\n", "trajectory:\n  mount_height: 2.56\n"),
                   "camera inside geometry: closer than 5 cm to the floor or ceiling of 'room'", 17);
  // 10 cm from the wall's surface is fine
  EXPECT_NO_THROW(ParseScene(Replace(Replace(Replace(kRoom, "    - [1.0, 1.5]", "    - [0.5, 0.15]"), "    - [3.0, 1.5]", "    - [3.0, 0.15]"),
                                     "trajectory:\n", "trajectory:\n  mount_forward: 0\n"),
                             "ok.yaml"));
}

// A texture lookup is the bilinear blend of the four texels around (u, v) of the level
// its footprint selects, to the bit, whatever the memory layout (blocks of texels), for
// a tiled power-of-two texture and a clamped one whose sides are no multiple of the
// block (a marker's).
TEST(TextureLookup, BilinearOnTheTexelsOfEachLevel) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  for (const bool wrap : {true, false}) {
    cv::Mat base(wrap ? 32 : 23, wrap ? 64 : 37, CV_32FC3);
    for (int y = 0; y < base.rows; ++y) {
      for (int x = 0; x < base.cols; ++x) base.at<cv::Vec3f>(y, x) = cv::Vec3f(unit(rng), unit(rng), unit(rng));
    }
    const Texture tex(base, wrap);
    std::vector<cv::Mat> levels{base};
    while (levels.back().cols > 4 && levels.back().rows > 4) {
      cv::Mat next;
      cv::resize(levels.back(), next, cv::Size(levels.back().cols / 2, levels.back().rows / 2), 0, 0, cv::INTER_AREA);
      levels.push_back(next);
    }
    for (int level = 0; level < static_cast<int>(levels.size()); ++level) {
      const cv::Mat& L = levels[static_cast<size_t>(level)];
      auto texel = [&](int x, int y) {
        if (wrap) {
          x &= L.cols - 1;
          y &= L.rows - 1;
        } else {
          x = std::clamp(x, 0, L.cols - 1);
          y = std::clamp(y, 0, L.rows - 1);
        }
        return L.at<cv::Vec3f>(y, x);
      };
      for (int k = 0; k < 500; ++k) {
        const float u = 1.4f * unit(rng) - 0.2f, v = 1.4f * unit(rng) - 0.2f;  // also outside [0, 1)
        const float footprint = level == 0 ? unit(rng) : std::ldexp(1.0f + unit(rng) * 0.99f, level);
        const Eigen::Vector3f got = tex.Sample(u, v, footprint);
        const float x = u * L.cols - 0.5f, y = v * L.rows - 0.5f;
        const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
        const float fx = x - x0, fy = y - y0;
        for (int c = 0; c < 3; ++c) {
          const float a = texel(x0, y0)[c], b = texel(x0 + 1, y0)[c], d0 = texel(x0, y0 + 1)[c], d1 = texel(x0 + 1, y0 + 1)[c];
          const float top = a + fx * (b - a), bottom = d0 + fx * (d1 - d0);
          ASSERT_EQ(got[c], top + fy * (bottom - top)) << "wrap " << wrap << " level " << level << " u " << u << " v " << v;
        }
      }
    }
  }
}

TEST(Motion, SmoothAndThroughTheWaypoints) {
  TrajectoryOptions o;
  o.waypoints.resize(4);
  o.waypoints[0].xy = Eigen::Vector2d(0, 0);
  o.waypoints[1].xy = Eigen::Vector2d(4, 0);
  o.waypoints[2].turn_deg = 90.0;
  o.waypoints[3].xy = Eigen::Vector2d(4, 3);
  const Motion m(o);
  EXPECT_GT(m.duration(), 7.0 / o.speed);
  EXPECT_THAT(m.Position(0.0), testing::IsNearMatrix(Eigen::Vector2d(0, 0), 1e-9));
  EXPECT_THAT(m.Position(m.duration()), testing::IsNearMatrix(Eigen::Vector2d(4, 3), 1e-9));
  // continuous velocity, bounded acceleration: speed never jumps between samples
  const double dt = 1e-3;
  double prev_speed = 0.0, max_jump = 0.0, max_speed = 0.0;
  Eigen::Vector2d prev = m.Position(0.0);
  for (double t = dt; t <= m.duration(); t += dt) {
    const Eigen::Vector2d p = m.Position(t);
    const double speed = (p - prev).norm() / dt;
    max_jump = std::max(max_jump, std::abs(speed - prev_speed));
    max_speed = std::max(max_speed, speed);
    prev = p;
    prev_speed = speed;
  }
  EXPECT_LT(max_jump, 2.0 * o.acceleration * dt + 1e-3);
  EXPECT_NEAR(max_speed, o.speed, 0.02);
  // the body faces along the path, then turns left by 90 degrees on the spot
  const Pose3 start = m.T_w_body(0.5), end = m.T_w_body(m.duration() - 0.1);
  EXPECT_NEAR(start.linear().col(0).x(), 1.0, 1e-2);
  EXPECT_NEAR(end.linear().col(0).y(), 1.0, 1e-2);
  // camera axes: z forward along body x, y down
  const Pose3 cam = m.T_w_c(0.5);
  EXPECT_GT(cam.linear().col(2).x(), 0.99);
  EXPECT_LT(cam.linear().col(1).z(), -0.99);
}

// A pause holds the body still where it was (no trot either); walking at full speed the
// body bobs by trot_amplitude twice a gait cycle and rolls by trot_roll_deg once.
TEST(Motion, PausesHoldStillAndTheTrotBobsAtItsFrequency) {
  TrajectoryOptions o;
  o.waypoints.resize(4);
  o.waypoints[0].xy = Eigen::Vector2d(0, 0);
  o.waypoints[1].xy = Eigen::Vector2d(6, 0);
  o.waypoints[2].pause_s = 2.0;
  o.waypoints[3].xy = Eigen::Vector2d(12, 0);
  const Motion m(o);
  const double dt = 1e-3;
  double still = 0.0;  // seconds at the pause's place, not moving
  for (double t = dt; t <= m.duration(); t += dt) {
    const Pose3 a = m.T_w_body(t - dt), b = m.T_w_body(t);
    if ((b.translation() - a.translation()).norm() < 1e-12 && (b.linear() - a.linear()).norm() < 1e-12) {
      EXPECT_THAT(b.translation(), testing::IsNearMatrix(Eigen::Vector3d(6, 0, 0), 1e-9)) << t;
      still += dt;
    }
  }
  EXPECT_NEAR(still, 2.0, 0.01);
  // the middle of the first straight, at full speed: 2 s of bob and roll
  double z_min = 1e9, z_max = -1e9, roll_max = 0.0;
  int z_ups = 0, roll_ups = 0;
  double z_prev = 0.0, roll_prev = 0.0;
  const double t0 = 0.5 * 6.0 / o.speed;
  for (double t = t0; t < t0 + 2.0; t += dt) {
    ASSERT_NEAR(m.Speed(t), o.speed, 1e-9);
    const Pose3 T = m.T_w_body(t);
    const double z = T.translation().z();
    const double roll = std::asin(std::clamp(T.linear()(2, 1) / std::cos(std::asin(-T.linear()(2, 0))), -1.0, 1.0));
    z_min = std::min(z_min, z);
    z_max = std::max(z_max, z);
    roll_max = std::max(roll_max, std::abs(roll));
    if (t > t0) {
      z_ups += z_prev < 0.0 && z >= 0.0;
      roll_ups += roll_prev < 0.0 && roll >= 0.0;
    }
    z_prev = z;
    roll_prev = roll;
  }
  EXPECT_NEAR(z_max, o.trot_amplitude, 1e-5);
  EXPECT_NEAR(z_min, -o.trot_amplitude, 1e-5);
  EXPECT_NEAR(roll_max * 180.0 / M_PI, o.trot_roll_deg, 1e-3);
  EXPECT_NEAR(z_ups, 2.0 * 2.0 * o.trot_frequency, 1.0);  // 2 s at twice the gait's rate
  EXPECT_NEAR(roll_ups, 2.0 * o.trot_frequency, 1.0);
}

TEST(Motion, CornersTurnNoFasterThanTheYawRate) {
  // A rounded corner walked facing along the path: the robot slows down into it so that
  // its yaw rate stays within yaw_rate_deg (at full speed this corner would take 100+ deg/s),
  // and is back at full speed on the straights.
  TrajectoryOptions o;
  o.waypoints.resize(3);
  o.waypoints[0].xy = Eigen::Vector2d(0, 0);
  o.waypoints[1].xy = Eigen::Vector2d(5, 0);
  o.waypoints[2].xy = Eigen::Vector2d(5, 5);
  o.trot_roll_deg = o.trot_pitch_deg = 0.0;
  const Motion m(o);
  EXPECT_THAT(m.Position(m.duration()), testing::IsNearMatrix(Eigen::Vector2d(5, 5), 1e-9));
  const double dt = 1e-3;
  auto yaw_at = [&](double t) {
    const Eigen::Matrix3d R = m.T_w_body(t).linear();
    return std::atan2(R(1, 0), R(0, 0));
  };
  double max_rate = 0.0, max_speed = 0.0, corner_speed = 1e9, turned = 0.0;
  for (double t = dt; t <= m.duration(); t += dt) {
    const double d = std::atan2(std::sin(yaw_at(t) - yaw_at(t - dt)), std::cos(yaw_at(t) - yaw_at(t - dt)));
    turned += d;
    max_rate = std::max(max_rate, std::abs(d) / dt);
    max_speed = std::max(max_speed, m.Speed(t));
    if ((m.Position(t) - Eigen::Vector2d(5, 0)).norm() < 0.3) corner_speed = std::min(corner_speed, m.Speed(t));
  }
  EXPECT_NEAR(turned, M_PI / 2, 1e-3);
  EXPECT_LE(max_rate, o.yaw_rate_deg * M_PI / 180.0 * 1.02);
  EXPECT_GT(max_rate, o.yaw_rate_deg * M_PI / 180.0 * 0.9) << "the corner is taken at the bound, not slower";
  EXPECT_NEAR(max_speed, o.speed, 1e-3);
  EXPECT_LT(corner_speed, 0.5 * o.speed);
  // a robot that holds its heading strafes round the corner at full speed
  o.heading = HeadingMode::kHold;
  const Motion strafe(o);
  EXPECT_LT(strafe.duration(), m.duration() - 0.5);
}

}  // namespace
}  // namespace mhslam::synth

namespace mhslam::synth {
namespace {

Scene LoadPaperScene(const std::string& name) {
  return LoadScene(mhslam::testing::SourcePath("scenes/" + name + ".yaml"));
}

// Times (10 Hz) at which each marker is in view: all corners in the image, facing the
// camera within 75 degrees, within 5 m, not occluded.
std::map<int, std::vector<double>> MarkerViews(const Scene& scene) {
  const SceneGeometry g = BuildGeometry(scene);
  const Motion motion(scene.trajectory);
  const Renderer renderer(scene, g);
  const CameraCalibration& k = scene.camera.calibration;
  std::map<int, std::vector<double>> views;
  for (double t = 0.0; t <= motion.duration(); t += 0.1) {
    const Pose3 T_w_c = motion.T_w_c(t), T_c_w = T_w_c.inverse();
    const Eigen::Vector3d cam = T_w_c.translation();
    for (const MarkerGeometry& m : g.markers) {
      const Eigen::Vector3d to_cam = cam - m.T_w_m.translation();
      if (to_cam.norm() > 5.0 || m.T_w_m.linear().col(2).dot(to_cam.normalized()) < std::cos(75.0 * M_PI / 180.0)) continue;
      bool ok = true;
      for (const Eigen::Vector3d& c : m.corners_w) {
        const Eigen::Vector3d p = T_c_w * c;
        const double u = k.fx * p.x() / p.z() + k.cx, v = k.fy * p.y() / p.z() + k.cy;
        const auto hit = renderer.Cast(cam, c - cam, (c - cam).norm() + 1.0);
        ok = ok && p.z() > 0.2 && u > 0 && v > 0 && u < k.image_width && v < k.image_height && hit &&
             *hit > (c - cam).norm() - 0.01;
      }
      if (ok) views[m.id].push_back(t);
    }
  }
  return views;
}

// Number of separate visits: runs of views with gaps under `gap` seconds.
int Visits(const std::vector<double>& times, double gap) {
  int visits = times.empty() ? 0 : 1;
  for (size_t i = 1; i < times.size(); ++i) visits += times[i] - times[i - 1] > gap;
  return visits;
}

TEST(PaperScenes, MarkerCountsAndLengthsOfTableI) {
  const std::map<std::string, size_t> markers = {{"seq01", 35}, {"seq02", 35}, {"seq03", 26},
                                                 {"seq04", 14}, {"seq05", 20}, {"seq06", 22}};
  for (const auto& [name, count] : markers) {
    SCOPED_TRACE(name);
    const Scene scene = LoadPaperScene(name);
    EXPECT_EQ(scene.markers.size(), count);
    const double minutes = Motion(scene.trajectory).duration() / 60.0;
    EXPECT_GE(minutes, 1.0);
    EXPECT_LE(minutes, 4.0);
    EXPECT_FALSE(scene.rooms.empty());
  }
}

TEST(PaperScenes, Seq04SeesNoMarkerTwice) {
  const auto views = MarkerViews(LoadPaperScene("seq04"));
  EXPECT_GE(views.size(), 12u) << "most markers are seen at all";
  for (const auto& [id, times] : views) EXPECT_EQ(Visits(times, 5.0), 1) << "marker " << id;
}

TEST(PaperScenes, Seq06RevisitsMarkers) {
  const auto views = MarkerViews(LoadPaperScene("seq06"));
  int revisited = 0;
  for (const auto& [id, times] : views) revisited += Visits(times, 20.0) >= 2;
  EXPECT_GE(revisited, 4);
}

}  // namespace
}  // namespace mhslam::synth
