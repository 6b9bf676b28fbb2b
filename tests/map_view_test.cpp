// Map renders: a map of known geometry (two walls of coloured points, a marker, a room
// between the walls, a trajectory) drawn from above lands where the top view's
// projection says, in the right colours; the reference frame of an evaluated run is
// recovered exactly; bad run folders are named errors.
#include <cmath>
#include <cstring>
#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/file_util.h"
#include "core/trajectory_io.h"
#include "eval/map_view.h"
#include "testing.h"

namespace mhslam::eval {
namespace {

using ::testing::HasSubstr;
using testing::TempDir;

struct PlyPoint {
  float x, y, z;
  unsigned char r, g, b;
  int wall;
};

std::string Ply(const std::vector<PlyPoint>& points, long declared = -1) {
  std::string body;
  for (const PlyPoint& p : points) {
    const float xyz[3] = {p.x, p.y, p.z};
    body.append(reinterpret_cast<const char*>(xyz), sizeof xyz);
    const unsigned char rgb[3] = {p.r, p.g, p.b};
    body.append(reinterpret_cast<const char*>(rgb), 3);
    body.append(reinterpret_cast<const char*>(&p.wall), 4);
  }
  return "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(declared >= 0 ? declared : static_cast<long>(points.size())) +
         "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
         "property uchar blue\nproperty int wall\nend_header\n" + body;
}

// Two walls facing each other across y (red at y = +1.5, green at y = -1.5), x in
// [0, 6], a marker on the red wall, the corridor's room in the middle, and a camera
// walking along x looking forward (image rows down = world -z: the view finds up = +z).
void WriteKnownRun(const TempDir& dir) {
  std::vector<PlyPoint> pts;
  for (int i = 0; i <= 60; ++i) {
    for (int k = 0; k <= 20; ++k) {
      const float x = 0.1f * i, z = 0.1f * k;
      pts.push_back({x, 1.5f, z, 230, 20, 20, 0});
      pts.push_back({x, -1.5f, z, 20, 200, 20, 1});
    }
  }
  pts.push_back({3.0f, 0.0f, 0.0f, 160, 160, 160, -1});
  dir.Write("map.ply", Ply(pts));
  dir.Write("map.yaml",
            "version: 1\nmarkers:\n"
            "  - {id: 7, size: 0.4, observations: 3, T_w_m: {position: [1.0, 1.49, 1.0], quaternion_xyzw: [0.7071068, 0, 0, 0.7071068]}}\n"
            "walls:\n"
            "  - {id: 0, plane: [0, -1, 0, 1.5], centre: [3, 1.5, 1], markers: [7]}\n"
            "  - {id: 1, plane: [0, 1, 0, 1.5], centre: [3, -1.5, 1], markers: []}\n"
            "rooms:\n"
            "  - {id: 1, name: corridor, kind: two-wall, centre: [4.5, 0, 1], anchor: [4.5, 0, 1], sides: [[0], [1]]}\n");
  Trajectory t;
  // camera: z forward = world +x, y down = world -z, x = world -y
  Eigen::Matrix3d R;
  R << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  for (int i = 0; i < 50; ++i) {
    Pose3 T = Pose3::Identity();
    T.linear() = R;
    T.translation() = Eigen::Vector3d(0.1 * i, 0.3 * std::sin(0.2 * i), 0.8);
    t.Append(100.0 + 0.1 * i, T);
  }
  WriteTrajectory(dir.File("trajectory.txt"), t, TrajectoryFormat::kTum);
}

std::array<int, 3> PixelAt(const MapRender& r, const Eigen::Vector3d& X) {
  const Eigen::Vector2d px = *r.top_projection * X.homogeneous();
  const int c = static_cast<int>(std::lround(px.x())), row = static_cast<int>(std::lround(px.y()));
  EXPECT_TRUE(c >= 0 && c < r.width && row >= 0 && row < r.height) << "pixel " << c << "," << row;
  const unsigned char* p = r.rgb.data() + (static_cast<size_t>(std::clamp(row, 0, r.height - 1)) * r.width + std::clamp(c, 0, r.width - 1)) * 3;
  return {p[0], p[1], p[2]};
}

TEST(MapView, TopViewDrawsKnownGeometryWhereAndHowItIs) {
  TempDir dir;
  WriteKnownRun(dir);
  MapViewSources s;
  s.run_dir = dir.path();
  const MapView v = ReadMapView(s);
  EXPECT_FALSE(v.aligned);
  EXPECT_NEAR(v.up.z(), 1.0, 1e-9);  // from the cameras' image-down direction
  EXPECT_EQ(v.points.size(), 61u * 21u * 2u + 1u);
  ASSERT_EQ(v.rooms.size(), 1u);
  EXPECT_EQ(v.rooms[0].wall_centres.size(), 2u);
  MapViewOptions o;
  o.kind = MapViewKind::kTop;
  o.width = 480, o.height = 360;
  o.labels = false;
  const MapRender r = RenderMapView(v, o);
  ASSERT_EQ(r.rgb.size(), 480u * 360u * 3u);
  ASSERT_TRUE(r.top_projection);
  // From above, each wall is a line of its colour (its top row is nearest the eye).
  const auto red = PixelAt(r, {4.5, 1.5, 2.0});
  EXPECT_GT(red[0], 180);
  EXPECT_LT(red[1], 80);
  const auto green = PixelAt(r, {4.5, -1.5, 2.0});
  EXPECT_GT(green[1], 150);
  EXPECT_LT(green[0], 80);
  // The room's cube, orange, at its centre; the trajectory blue; empty floor white.
  const auto room = PixelAt(r, {4.5, 0.0, 1.0});
  EXPECT_GT(room[0], 150);
  EXPECT_GT(room[0], room[2] + 80);
  const auto traj = PixelAt(r, {1.2, 0.3 * std::sin(2.4), 0.8});
  EXPECT_GT(traj[2], traj[0] + 60);
  const auto floor = PixelAt(r, {5.8, -0.8, 0.0});
  EXPECT_EQ(floor, (std::array<int, 3>{255, 255, 255}));
  // The marker on the red wall, black from above.
  const auto marker = PixelAt(r, {1.0, 1.49 - 0.01, 1.0});
  EXPECT_LT(marker[0] + marker[1] + marker[2], 120);

  // Both views side by side: the right half is drawn too (not blank) and differs.
  o.kind = MapViewKind::kBoth;
  o.width = 800;
  const MapRender both = RenderMapView(v, o);
  double sum = 0, sum2 = 0;
  size_t n = 0;
  for (int row = 0; row < both.height; ++row) {
    for (int c = both.width / 2; c < both.width; ++c) {
      const double g = both.rgb[(static_cast<size_t>(row) * both.width + c) * 3 + 1];
      sum += g, sum2 += g * g, ++n;
    }
  }
  const double var = sum2 / n - (sum / n) * (sum / n);
  EXPECT_GT(var, 100.0) << "the perspective half is blank";
}

TEST(MapView, AnEvaluatedRunIsDrawnInTheReferenceFrame) {
  TempDir dir;
  WriteKnownRun(dir);
  // trajectory_aligned.txt = S * trajectory.txt for a known rigid S (as mhslam eval writes it)
  Sim3 S;
  S.rotation = Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, -0.3, 1.0).normalized()).toRotationMatrix();
  S.translation = Eigen::Vector3d(5.0, -2.0, 0.3);
  const Trajectory t = ReadTrajectory(dir.File("trajectory.txt"));
  Trajectory a;
  for (size_t i = 0; i < t.size(); ++i) a.Append(t.stamps[i], S.Apply(t.pose(i)));
  WriteTrajectory(dir.File("trajectory_aligned.txt"), a, TrajectoryFormat::kTum);
  MapViewSources s;
  s.run_dir = dir.path();
  const MapView v = ReadMapView(s);
  EXPECT_TRUE(v.aligned);
  EXPECT_EQ(v.up, Eigen::Vector3d::UnitZ());
  EXPECT_THAT(v.points.back().position.cast<double>(), testing::IsNearMatrix(S * Eigen::Vector3d(3, 0, 0), 1e-5));
  EXPECT_THAT(v.rooms[0].centre, testing::IsNearMatrix(S * Eigen::Vector3d(4.5, 0, 1), 1e-6));
  EXPECT_THAT(v.markers[0].T_w_m.translation(), testing::IsNearMatrix(S * Eigen::Vector3d(1.0, 1.49, 1.0), 1e-6));
}

TEST(MapView, BadRunFoldersAreNamedErrors) {
  TempDir dir;
  WriteKnownRun(dir);
  MapViewSources s;
  s.run_dir = dir.path();
  auto expect_error = [&](const std::string& what) {
    try {
      ReadMapView(s);
      ADD_FAILURE() << "no error for " << what;
    } catch (const InputError& e) {
      EXPECT_THAT(e.what(), HasSubstr(what));
    }
  };
  s.reference_cloud = dir.Write("cloud.pcd", "x");
  expect_error("run `mhslam eval SEQ");  // a reference cloud needs the reference frame
  s.reference_cloud.clear();
  const std::string ply = ReadFile(dir.File("map.ply"));
  dir.Write("map.ply", ply.substr(0, ply.size() - 100));
  expect_error("cut short");
  dir.Write("map.ply", "ply\nformat ascii 1.0\nelement vertex 0\nend_header\n");
  expect_error("expected binary_little_endian");
  dir.Write("map.ply", "not a ply");
  expect_error("not a PLY file");
  std::filesystem::remove(dir.File("map.ply"));
  expect_error("map.ply: missing");
  // Nothing at all to draw.
  TempDir empty;
  empty.Write("map.ply", Ply({}));
  empty.Write("map.yaml", "version: 1\nmarkers: []\nwalls: []\nrooms: []\n");
  empty.Write("trajectory.txt", "");
  s.run_dir = empty.path();
  const MapView v = ReadMapView(s);
  EXPECT_THROW(RenderMapView(v, {}), InputError);
}

TEST(MapView, TheCliWritesAPngOfTheRequestedSize) {
  TempDir dir;
  WriteKnownRun(dir);
  std::string out, err;
  ASSERT_EQ(testing::RunCli("view " + dir.path() + " -o " + dir.File("map.png") + " --size 640x320", &out, &err), 0) << err;
  const cv::Mat img = cv::imread(dir.File("map.png"));
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 640);
  EXPECT_EQ(img.rows, 320);
  EXPECT_THAT(err, HasSubstr("in the SLAM frame"));
  EXPECT_EQ(testing::RunCli("view " + dir.path() + " -o " + dir.File("x.png") + " --view sideways", &out, &err), 2);
  EXPECT_THAT(err, HasSubstr("expected top, perspective or both"));
}

}  // namespace
}  // namespace mhslam::eval
