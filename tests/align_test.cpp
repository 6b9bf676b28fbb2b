#include "eval/align.h"

#include <random>

#include "core/error.h"
#include "tests/testing.h"

namespace mhslam::eval {
namespace {

using testing::IsNearMatrix;
using testing::MakeTrajectory;

Sim3 KnownSim3() {
  Sim3 S;
  S.rotation = (Eigen::AngleAxisd(0.8, Eigen::Vector3d(0.2, -0.5, 1.0).normalized())).toRotationMatrix();
  S.translation = Eigen::Vector3d(4.0, -2.5, 0.7);
  S.scale = 2.3;
  return S;
}

// est = S_est_ref applied to the reference, i.e. S_ref_est = S^-1.
Trajectory Moved(const Trajectory& ref, const Sim3& S_est_ref) { return ApplyAlignment(S_est_ref, ref); }

TEST(Umeyama, RecoversKnownSim3NoiseFree) {
  const Trajectory ref = MakeTrajectory(400);
  const Sim3 S_est_ref = KnownSim3();
  const Trajectory est = Moved(ref, S_est_ref);
  const Sim3 S = ComputeAlignment(ref, est, AlignmentMode::kSim3);
  const Sim3 expected = S_est_ref.Inverse();
  EXPECT_THAT(S.rotation, IsNearMatrix(expected.rotation, 1e-9));
  EXPECT_THAT(S.translation, IsNearMatrix(expected.translation, 1e-9));
  EXPECT_NEAR(S.scale, expected.scale, 1e-9);
  const Trajectory aligned = ApplyAlignment(S, est);
  for (size_t i = 0; i < ref.size(); ++i) {
    ASSERT_THAT(aligned.positions[i], IsNearMatrix(ref.positions[i], 1e-9));
    ASSERT_NEAR(aligned.orientations[i].angularDistance(ref.orientations[i]), 0.0, 1e-9);
  }
}

TEST(Umeyama, RecoversKnownSE3NoiseFree) {
  const Trajectory ref = MakeTrajectory(300);
  Sim3 S_est_ref = KnownSim3();
  S_est_ref.scale = 1.0;
  const Trajectory est = Moved(ref, S_est_ref);
  const Sim3 S = ComputeAlignment(ref, est, AlignmentMode::kSE3);
  EXPECT_THAT(S.rotation, IsNearMatrix(S_est_ref.Inverse().rotation, 1e-9));
  EXPECT_THAT(S.translation, IsNearMatrix(S_est_ref.Inverse().translation, 1e-9));
  EXPECT_EQ(S.scale, 1.0);
}

TEST(Umeyama, NoisyRecoveryWithinExpectedError) {
  // Isotropic position noise sigma per axis: the residual RMSE after alignment is
  // sigma * sqrt(3 (n - 7) / n) in expectation (7 Sim(3) dof fitted), and the
  // parameters are recovered to O(sigma / sqrt(n)).
  const size_t n = 2000;
  const double sigma = 0.01;
  const Trajectory ref = MakeTrajectory(n);
  const Sim3 S_est_ref = KnownSim3();
  Trajectory est = Moved(ref, S_est_ref);
  std::mt19937 rng(42);
  std::normal_distribution<double> noise(0.0, sigma * S_est_ref.scale);
  for (auto& p : est.positions) p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  const Sim3 S = ComputeAlignment(ref, est, AlignmentMode::kSim3);
  const Sim3 expected = S_est_ref.Inverse();
  EXPECT_NEAR(S.scale, expected.scale, 5e-4);
  EXPECT_LT(RotationAngle(S.rotation.transpose() * expected.rotation), 1e-3);
  EXPECT_THAT(S.translation, IsNearMatrix(expected.translation, 5e-3));
  const Trajectory aligned = ApplyAlignment(S, est);
  double sse = 0.0;
  for (size_t i = 0; i < n; ++i) sse += (aligned.positions[i] - ref.positions[i]).squaredNorm();
  const double rmse = std::sqrt(sse / n);
  const double expected_rmse = sigma * std::sqrt(3.0 * (n - 7.0) / n);
  EXPECT_NEAR(rmse, expected_rmse, 0.05 * expected_rmse);
}

TEST(Umeyama, ReflectionIsNotReturned) {
  // A mirrored copy must still give a proper rotation (det +1).
  const Trajectory ref = MakeTrajectory(100);
  Trajectory est = ref;
  for (auto& p : est.positions) p.x() = -p.x();
  const Sim3 S = ComputeAlignment(ref, est, AlignmentMode::kSE3);
  EXPECT_NEAR(S.rotation.determinant(), 1.0, 1e-12);
}

TEST(Umeyama, DegenerateAndTooFewPairsAreInputErrors) {
  Trajectory line;
  for (int i = 0; i < 10; ++i) {
    Pose3 T = Pose3::Identity();
    T.translation() = Eigen::Vector3d(i, 2.0 * i, 0.0);
    line.Append(i, T);
  }
  EXPECT_FALSE(Umeyama(line.positions, line.positions, true, line.size()).has_value());
  EXPECT_THROW(ComputeAlignment(line, line, AlignmentMode::kSE3), InputError);
  const Trajectory two = MakeTrajectory(2);
  EXPECT_THROW(ComputeAlignment(two, two, AlignmentMode::kSim3), InputError);
  EXPECT_NO_THROW(ComputeAlignment(two, two, AlignmentMode::kOrigin));
  EXPECT_NO_THROW(ComputeAlignment(two, two, AlignmentMode::kNone));
}

TEST(Alignment, NToAlignUsesOnlyTheFirstPairs) {
  const Trajectory ref = MakeTrajectory(200);
  Sim3 S_est_ref = KnownSim3();
  S_est_ref.scale = 1.0;
  Trajectory est = Moved(ref, S_est_ref);
  // corrupt the tail: alignment from the first 100 pairs is unaffected
  for (size_t i = 100; i < est.size(); ++i) est.positions[i] += Eigen::Vector3d(5, 5, 5);
  const Sim3 S = ComputeAlignment(ref, est, AlignmentMode::kSE3, 100);
  EXPECT_THAT(S.translation, IsNearMatrix(S_est_ref.Inverse().translation, 1e-9));
}

TEST(Alignment, OriginAndScaleModes) {
  const Trajectory ref = MakeTrajectory(50);
  const Sim3 S_est_ref = KnownSim3();
  const Trajectory est = Moved(ref, S_est_ref);
  const Sim3 origin = ComputeAlignment(ref, est, AlignmentMode::kOrigin);
  EXPECT_THAT(ApplyAlignment(origin, est).pose(0), testing::IsNearPose(ref.pose(0), 1e-12));
  EXPECT_EQ(origin.scale, 1.0);
  const Sim3 scale = ComputeAlignment(ref, est, AlignmentMode::kScale);
  EXPECT_NEAR(scale.scale, 1.0 / S_est_ref.scale, 1e-9);
  EXPECT_THAT(scale.rotation, IsNearMatrix(Eigen::Matrix3d::Identity(), 0.0));
  EXPECT_THAT(scale.translation, IsNearMatrix(Eigen::Vector3d::Zero(), 0.0));
}


TEST(PoseAlignment, RecoversKnownSE3NoiseFree) {
  const Trajectory ref = MakeTrajectory(300);
  Sim3 S_est_ref = KnownSim3();
  S_est_ref.scale = 1.0;
  const Trajectory est = Moved(ref, S_est_ref);
  const Sim3 S = PoseAlignment(ref, est, AssociateByIndex(ref, est));
  EXPECT_THAT(S.rotation, IsNearMatrix(S_est_ref.Inverse().rotation, 1e-9));
  EXPECT_THAT(S.translation, IsNearMatrix(S_est_ref.Inverse().translation, 1e-9));
  EXPECT_EQ(S.scale, 1.0);
  EXPECT_THROW(PoseAlignment(ref, est, Association{}), InputError);
}

// A 10 m corridor walk (2 cm of sideways and 1 cm of height wobble) with 3 cm position
// and 0.5 deg orientation noise: the positions alone leave the roll about the walk to
// the noise; with the orientations it is recovered.
TEST(PoseAlignment, FixesTheRollAboutAStraightWalkThatPositionsLeaveFree) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 1.0);
  Trajectory ref;
  for (int i = 0; i < 1000; ++i) {
    ref.positions.emplace_back(0.01 * i, 0.02 * std::sin(i / 20.0), 1.2 + 0.01 * std::sin(i / 7.0));
    ref.orientations.emplace_back(Eigen::AngleAxisd(0.3 * std::sin(i / 50.0), Eigen::Vector3d::UnitZ()) *
                                  Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitX()));
  }
  Sim3 S_est_ref = KnownSim3();
  S_est_ref.scale = 1.0;
  Trajectory est = Moved(ref, S_est_ref);
  for (size_t i = 0; i < est.size(); ++i) {
    est.positions[i] += 0.03 * Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    const Eigen::Vector3d axis = Eigen::Vector3d(noise(rng), noise(rng), noise(rng)).normalized();
    est.orientations[i] = (Eigen::AngleAxisd(0.5 * M_PI / 180.0, axis) * est.orientations[i]).normalized();
  }
  const Eigen::Matrix3d truth = S_est_ref.Inverse().rotation;
  auto error_deg = [&](const Sim3& S) {
    return Eigen::AngleAxisd(S.rotation.transpose() * truth).angle() * 180.0 / M_PI;
  };
  const double positions_only = error_deg(ComputeAlignment(ref, est, AlignmentMode::kSE3));
  const double poses = error_deg(PoseAlignment(ref, est, AssociateByIndex(ref, est)));
  RecordProperty("positions_only_deg", std::to_string(positions_only));
  RecordProperty("poses_deg", std::to_string(poses));
  EXPECT_GT(positions_only, 3.0);
  EXPECT_LT(poses, 0.3);
}

}  // namespace
}  // namespace mhslam::eval
