// Reference planes from point clouds: a real laser scan (published figures in
// ../shared/testdata/README.md) and a rendered LiDAR cloud whose walls are known exactly.
#include "eval/reference_walls.h"

#include <map>

#include "core/error.h"
#include "synth/lidar.h"
#include "synth/scene_io.h"
#include "tests/testing.h"

namespace mhslam::eval {
namespace {

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(std::abs(a.dot(b)), 0.0, 1.0)) * 180.0 / M_PI;
}

TEST(ReferenceWalls, RealRoomScan) {
  if (!testing::RequireTestdata("lidar/room_scan1.pcd")) return;
  const auto points = ReadPointCloud(testing::TestdataPath("lidar/room_scan1.pcd"));
  EXPECT_EQ(points.size(), 112586u);
  const auto planes = ExtractPlanes(points);
  const ExtractedPlane* floor = nullptr;
  const ExtractedPlane* ceiling = nullptr;
  std::vector<const ExtractedPlane*> walls;
  for (const auto& p : planes) {
    if (p.kind == PlaneKind::kFloor) floor = &p;
    if (p.kind == PlaneKind::kCeiling) ceiling = &p;
    if (p.kind == PlaneKind::kWall) walls.push_back(&p);
  }
  ASSERT_NE(floor, nullptr);
  ASSERT_NE(ceiling, nullptr);
  EXPECT_LT(AngleDeg(floor->normal, Eigen::Vector3d::UnitZ()), 2.0);
  EXPECT_NEAR(floor->centroid.z(), -1.27, 0.05);
  EXPECT_GT(ceiling->centroid.z(), 1.5);
  EXPECT_GE(walls.size(), 4u);
  // the walls the README lists: x = -2.60, y = -1.46, y = 3.07
  auto has_wall = [&](const Eigen::Vector3d& axis, double at) {
    for (const ExtractedPlane* w : walls) {
      if (AngleDeg(w->normal, axis) < 3.0 && std::abs(std::abs(w->d) - std::abs(at)) < 0.06 &&
          std::abs(w->centroid.dot(axis) - at) < 0.1) {
        return true;
      }
    }
    return false;
  };
  EXPECT_TRUE(has_wall(Eigen::Vector3d::UnitX(), -2.60));
  EXPECT_TRUE(has_wall(Eigen::Vector3d::UnitY(), -1.46));
  EXPECT_TRUE(has_wall(Eigen::Vector3d::UnitY(), 3.07));
}

TEST(ReferenceWalls, RenderedLidarRecoversEveryTrueWall) {
  using namespace mhslam::synth;
  const Scene scene = LoadScene(mhslam::testing::SourcePath("scenes/corridor_small.yaml"));
  const SceneGeometry g = BuildGeometry(scene);
  const Motion motion(scene.trajectory);
  const Renderer renderer(scene, g);
  const auto points = SimulateLidar(scene, renderer, motion, 0.0, motion.duration(), 1000000);
  const auto planes = ExtractPlanes(points);
  // A wall must be recovered when the LiDAR saw its face: a 25 cm grid on it, seen
  // from the sensor positions (every second) in front of it without occlusion.
  std::vector<Eigen::Vector3d> sensors;
  for (double t = 0.0; t <= motion.duration(); t += 1.0) sensors.push_back(motion.T_w_body(t) * Eigen::Vector3d(0, 0, scene.lidar.height));
  int checked = 0;
  for (const WallGeometry& w : g.walls) {
    int grid = 0, seen = 0;
    for (const Eigen::Vector4d& r : w.SolidRects()) {
      for (double s = r[0] + 0.125; s < r[1]; s += 0.25) {
        for (double z = r[2] + 0.125; z < r[3]; z += 0.25) {
          const Eigen::Vector3d q = w.Point(s, z);
          ++grid;
          for (const Eigen::Vector3d& o : sensors) {
            const Eigen::Vector3d ray = q - o;
            if (w.normal.dot(-ray) <= 0.1 * ray.norm() || ray.norm() > 15.0) continue;
            const auto hit = renderer.Cast(o, ray, ray.norm() + 1.0);
            if (hit && *hit > ray.norm() - 0.02) {
              ++seen;
              break;
            }
          }
        }
      }
    }
    if (grid < 20 || seen < 0.3 * grid) continue;  // hardly scanned
    const int on = seen;
    ++checked;
    // offsets are measured at the wall (a plane's d at the origin amplifies a tiny tilt)
    const Eigen::Vector3d centre = w.Point(0.5 * w.length, 0.5 * w.height);
    auto offset = [&](const ExtractedPlane& p) { return std::abs(p.normal.dot(centre) + p.d); };
    const ExtractedPlane* best = nullptr;
    for (const auto& p : planes) {
      if (p.kind != PlaneKind::kWall || AngleDeg(p.normal, w.normal) > 2.0 || offset(p) > 0.05) continue;
      if (!best || p.inliers > best->inliers) best = &p;
    }
    ASSERT_NE(best, nullptr) << w.id << " (" << on << " grid points seen)";
    EXPECT_LT(AngleDeg(best->normal, w.normal), 0.5) << w.id;
    EXPECT_LT(offset(*best), 0.01) << w.id << " n " << best->normal.transpose() << " c " << best->centroid.transpose() << " inliers " << best->inliers << " rms " << best->rms << " true d " << w.d << " on " << on;
    // the normal points into the scanned space, as the true one does
    EXPECT_GT(best->normal.dot(w.normal), 0.0) << w.id;
  }
  EXPECT_GE(checked, 4);
}

TEST(ReferenceWalls, BadInput) {
  EXPECT_THROW(ExtractPlanes({}), InputError);
  EXPECT_THROW(ExtractPlanes({Eigen::Vector3f(0, 0, std::nanf(""))}), InputError);
  EXPECT_THROW(ReadPointCloud("/nonexistent/cloud.pcd"), InputError);
  testing::TempDir tmp;
  EXPECT_THROW(ReadPointCloud(tmp.Write("junk.pcd", "not a point cloud\n")), InputError);
  EXPECT_THROW(ReadPointCloud(tmp.Write("empty.pcd", "")), InputError);
  EXPECT_THROW(ReadPointCloud(tmp.Write("noxyz.pcd", "VERSION .7\nFIELDS a b\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2\n")),
               InputError);
  EXPECT_THROW(ReadPointCloud(tmp.Write("short.pcd", "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1000\nHEIGHT 1\nPOINTS 1000\nDATA binary\nabc")),
               InputError);
  EXPECT_THROW(ReadPointCloud(tmp.Write("bad.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n")), InputError);
  const auto ok = ReadPointCloud(tmp.Write("ok.pcd", "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 nan\n"));
  EXPECT_EQ(ok.size(), 1u);  // the non-finite point is dropped
  PlaneExtractionOptions o;
  o.distance_threshold = 0.0;
  EXPECT_THROW(ExtractPlanes({Eigen::Vector3f::Zero()}, o), InputError);
  // a cloud without any plane: no walls, no crash
  std::vector<Eigen::Vector3f> sparse;
  for (int i = 0; i < 50; ++i) sparse.emplace_back(i * 0.37f, std::sin(i * 1.3f) * 5, std::cos(i * 0.7f) * 3);
  EXPECT_TRUE(ExtractPlanes(sparse).empty());
}

}  // namespace
}  // namespace mhslam::eval
