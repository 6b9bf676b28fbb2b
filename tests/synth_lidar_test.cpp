// The simulated LiDAR against the exact scene: every point near a true surface, and
// the true wall planes recovered by fitting the points on them.
#include <Eigen/Eigenvalues>

#include "synth/lidar.h"
#include "synth/scene_io.h"
#include "tests/testing.h"

namespace mhslam::synth {
namespace {

// Distance from p to the rectangle origin + [s0,s1] axis + [z0,z1] up of a wall.
double DistanceToRect(const WallGeometry& w, const Eigen::Vector4d& r, const Eigen::Vector3d& p) {
  const Eigen::Vector3d rel = p - w.origin;
  const double s = std::clamp(rel.dot(w.axis), r[0], r[1]), z = std::clamp(rel.z(), r[2], r[3]);
  return (p - w.Point(s, z)).norm();
}

double DistanceToScene(const Scene& scene, const SceneGeometry& g, const Eigen::Vector3d& p) {
  double best = 1e9;
  for (const WallGeometry& w : g.walls) {
    for (const Eigen::Vector4d& r : w.SolidRects()) best = std::min(best, DistanceToRect(w, r, p));
  }
  for (const Space& sp : scene.spaces) {
    const Eigen::Vector2d q(std::clamp(p.x(), sp.min.x(), sp.max.x()), std::clamp(p.y(), sp.min.y(), sp.max.y()));
    const double planar = (p.head<2>() - q).norm();
    best = std::min(best, std::hypot(planar, p.z()));
    best = std::min(best, std::hypot(planar, p.z() - sp.height));
  }
  return best;
}

TEST(SynthLidar, PointsLieOnTrueSurfacesAndWallPlanesAreRecovered) {
  const Scene scene = LoadScene(mhslam::testing::SourcePath("scenes/corridor_small.yaml"));
  const SceneGeometry g = BuildGeometry(scene);
  const Motion motion(scene.trajectory);
  const Renderer renderer(scene, g);
  LidarStats stats;
  const auto points = SimulateLidar(scene, renderer, motion, 0.0, 6.0, 3000000, &stats);
  ASSERT_GT(points.size(), 10000u);
  EXPECT_NEAR(static_cast<double>(stats.returns) / stats.rays, 1.0 - scene.lidar.dropout, 0.1);
  const double sigma = scene.lidar.range_noise;
  size_t outliers = 0;
  for (const Eigen::Vector3f& p : points) outliers += DistanceToScene(scene, g, p.cast<double>()) > 4.0 * sigma;
  EXPECT_EQ(outliers, 0u);

  int fitted = 0;
  for (const char* id : {"corridor/north", "corridor/south"}) {
    const WallGeometry* w = g.FindWall(id);
    std::vector<Eigen::Vector3d> on;
    for (const Eigen::Vector3f& pf : points) {
      const Eigen::Vector3d p = pf.cast<double>();
      const Eigen::Vector3d rel = p - w->origin;
      if (std::abs(w->normal.dot(p) + w->d) < 4 * sigma && rel.dot(w->axis) > 0.2 && rel.dot(w->axis) < w->length - 0.2 &&
          rel.z() > 0.2 && rel.z() < w->height - 0.2) {
        on.push_back(p);
      }
    }
    ASSERT_GT(on.size(), 500u) << id;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& p : on) mean += p;
    mean /= on.size();
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const auto& p : on) cov += (p - mean) * (p - mean).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    Eigen::Vector3d n = eig.eigenvectors().col(0);
    if (n.dot(w->normal) < 0) n = -n;
    const double d = -n.dot(mean);
    EXPECT_LT(std::acos(std::min(1.0, n.dot(w->normal))) * 180.0 / M_PI, 0.5) << id;
    EXPECT_LT(std::abs(d - w->d), 0.01) << id;
    ++fitted;
  }
  EXPECT_EQ(fitted, 2);
}

}  // namespace
}  // namespace mhslam::synth
