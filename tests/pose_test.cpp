#include "core/pose.h"

#include <random>

#include "tests/testing.h"

namespace mhslam {
namespace {

Sim3 RandomSim3(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Sim3 S;
  S.rotation = Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized().toRotationMatrix();
  S.translation = Eigen::Vector3d(n(rng), n(rng), n(rng));
  S.scale = std::exp(0.5 * n(rng));
  return S;
}

TEST(Sim3, ComposeAndInverse) {
  std::mt19937 rng(3);
  const Sim3 A = RandomSim3(rng), B = RandomSim3(rng);
  const Eigen::Vector3d p(0.3, -1.2, 2.0);
  EXPECT_THAT((A * B) * p, testing::IsNearMatrix(A * (B * p), 1e-12));
  EXPECT_THAT(A.Inverse() * (A * p), testing::IsNearMatrix(p, 1e-12));
  const Pose3 T = Sim3::FromPose(A.RigidPart()).RigidPart();
  EXPECT_THAT(T, testing::IsNearPose(A.RigidPart(), 0.0));
}

TEST(RotationAngle, MatchesAngleAxisAcrossTheRange) {
  for (double angle : {0.0, 1e-9, 1e-4, 0.5, 2.0, M_PI - 1e-6, M_PI}) {
    const Eigen::Matrix3d R = Eigen::AngleAxisd(angle, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    EXPECT_NEAR(RotationAngle(R), angle, 1e-9) << angle;
  }
}

TEST(Pose, FromTumQuaternionOrder) {
  // TUM order is x y z w: (0 0 sin(a/2) cos(a/2)) rotates by a about z
  const double a = 0.7;
  const Pose3 T = PoseFromPositionQuatXYZW(Eigen::Vector3d(1, 2, 3), 0, 0, std::sin(a / 2), std::cos(a / 2));
  EXPECT_THAT(T.linear(), testing::IsNearMatrix(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix(), 1e-15));
  // p_a = T_a_b * p_b
  EXPECT_THAT(T * Eigen::Vector3d(1, 0, 0),
              testing::IsNearMatrix(Eigen::Vector3d(1 + std::cos(a), 2 + std::sin(a), 3), 1e-15));
}

}  // namespace
}  // namespace mhslam
