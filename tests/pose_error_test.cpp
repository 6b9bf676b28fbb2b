#include "eval/pose_error.h"

#include "core/error.h"
#include "tests/testing.h"

namespace mhslam::eval {
namespace {

using ::testing::ElementsAre;
using ::testing::Pair;
using testing::MakeTrajectory;

TEST(Statistics, DefinedAsEvoAndNumpy) {
  const ErrorStatistics s = ComputeStatistics({4.0, 1.0, 3.0, 2.0});
  EXPECT_EQ(s.count, 4u);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);  // mean of the two middle values
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(1.25));  // population (ddof = 0)
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(7.5));
  EXPECT_DOUBLE_EQ(s.sse, 30.0);
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.max, 4.0);
  EXPECT_DOUBLE_EQ(ComputeStatistics({3.0, 1.0, 2.0}).median, 2.0);
}

// A straight line along x with `step` metres between poses, 4 Hz stamps from 0,
// and a yaw of `yaw_step_deg` more at every pose.
Trajectory Line(size_t n, double step, double yaw_step_deg = 0.0) {
  Trajectory t;
  for (size_t i = 0; i < n; ++i) {
    Pose3 T = Pose3::Identity();
    T.translation() = Eigen::Vector3d(step * i, 0, 0);
    T.linear() = Eigen::AngleAxisd(i * yaw_step_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    t.Append(0.25 * i, T);
  }
  return t;
}

TEST(Ate, ConstantOffsetWithoutAlignment) {
  const Trajectory ref = MakeTrajectory(100);
  Trajectory est = ref;
  for (auto& p : est.positions) p += Eigen::Vector3d(0.03, -0.04, 0.0);
  AteOptions o;
  o.alignment = AlignmentMode::kNone;
  const AteResult r = ComputeAte(ref, est, o);
  EXPECT_EQ(r.stats.count, 100u);
  EXPECT_NEAR(r.stats.rmse, 0.05, 1e-12);
  EXPECT_NEAR(r.stats.std, 0.0, 1e-12);
  o.alignment = AlignmentMode::kSE3;  // a pure offset is removed by the alignment
  EXPECT_NEAR(ComputeAte(ref, est, o).stats.rmse, 0.0, 1e-9);
}

TEST(Ate, RotationRelations) {
  const Trajectory ref = MakeTrajectory(60);
  Trajectory est = ref;
  const Eigen::Quaterniond delta(Eigen::AngleAxisd(2.0 * M_PI / 180.0, Eigen::Vector3d::UnitY()));
  for (auto& q : est.orientations) q = q * delta;  // 2 degrees about each camera's own y
  AteOptions o;
  o.alignment = AlignmentMode::kNone;
  o.relation = PoseRelation::kRotationAngleDeg;
  EXPECT_NEAR(ComputeAte(ref, est, o).stats.mean, 2.0, 1e-9);
  o.relation = PoseRelation::kRotationAngleRad;
  EXPECT_NEAR(ComputeAte(ref, est, o).stats.max, 2.0 * M_PI / 180.0, 1e-11);
  o.relation = PoseRelation::kRotationPart;  // chordal: 2 sqrt(2) sin(a/2)
  EXPECT_NEAR(ComputeAte(ref, est, o).stats.mean, 2.0 * std::sqrt(2.0) * std::sin(M_PI / 180.0), 1e-11);
  o.relation = PoseRelation::kFullTransformation;  // no translation error: same as rot_part
  EXPECT_NEAR(ComputeAte(ref, est, o).stats.mean, 2.0 * std::sqrt(2.0) * std::sin(M_PI / 180.0), 1e-11);
}

TEST(RpePairs, Frames) {
  const Trajectory t = Line(10, 0.25);
  RpeOptions o;
  o.delta = 3;
  EXPECT_THAT(RpePairs(t, o), ElementsAre(Pair(0, 3), Pair(3, 6), Pair(6, 9)));
  o.all_pairs = true;
  EXPECT_EQ(RpePairs(t, o).size(), 7u);
}

TEST(RpePairs, PathMetresAsEvo) {
  const Trajectory t = Line(13, 0.25);
  RpeOptions o;
  o.delta = 1.0;
  o.delta_unit = DeltaUnit::kMeters;
  // evo counts the path from the first pose; ids where it reaches delta: 4, 8, 12
  EXPECT_THAT(RpePairs(t, o), ElementsAre(Pair(4, 8), Pair(8, 12)));
  o.all_pairs = true;
  const auto all = RpePairs(t, o);
  ASSERT_EQ(all.size(), 9u);
  for (const auto& [i, j] : all) EXPECT_EQ(j, i + 4);
}

TEST(RpePairs, SecondsAndDegrees) {
  const Trajectory t = Line(9, 0.25, 15.0);
  RpeOptions o;
  o.delta = 1.0;
  o.delta_unit = DeltaUnit::kSeconds;
  EXPECT_THAT(RpePairs(t, o), ElementsAre(Pair(0, 4), Pair(4, 8)));
  o.all_pairs = true;
  EXPECT_EQ(RpePairs(t, o).size(), 5u);
  o.all_pairs = false;
  o.delta = 29.0;
  o.delta_unit = DeltaUnit::kDegrees;
  EXPECT_THAT(RpePairs(t, o), ElementsAre(Pair(0, 2), Pair(2, 4), Pair(4, 6), Pair(6, 8)));
  o.delta = 100.0;
  o.delta_unit = DeltaUnit::kFrames;
  EXPECT_THROW(RpePairs(t, o), InputError);
}

TEST(Rpe, InvariantToAGlobalTransformAndSensitiveToScale) {
  const Trajectory ref = MakeTrajectory(90);
  Sim3 G;
  G.rotation = Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  G.translation = Eigen::Vector3d(3, 2, 1);
  RpeOptions o;
  o.delta = 5;
  const RpeResult same = ComputeRpe(ref, ApplyAlignment(G, ref), o);
  EXPECT_NEAR(same.translation.max, 0.0, 1e-12);
  EXPECT_NEAR(same.rotation_deg.max, 0.0, 1e-6);
  // doubling the positions makes each relative translation error the pose distance
  Trajectory twice = ref;
  for (auto& p : twice.positions) p *= 2.0;
  const RpeResult r = ComputeRpe(ref, twice, o);
  ASSERT_EQ(r.pairs.size(), r.translation_errors.size());
  for (size_t k = 0; k < r.pairs.size(); ++k) {
    const auto [i, j] = r.pairs[k];
    EXPECT_NEAR(r.translation_errors[k], (ref.positions[j] - ref.positions[i]).norm(), 1e-12);
  }
}

// A map whose scale halves at 10 m (as a monocular map's at a turn), moved and turned as
// a whole: the scale along the path reads 1 before, 0.5 after, and points at the place;
// a turn on the spot in between is not measured (no displacement); a map of twice the
// size reads 2 everywhere.
TEST(ScaleDrift, FindsWhereTheScaleChangedWithoutAnyAlignment) {
  Trajectory ref = Line(81, 0.25);  // 20 m along x, 4 Hz
  for (int k = 0; k < 8; ++k) {      // 2 s turning on the spot at x = 20 m
    Pose3 T = ref.pose(ref.size() - 1);
    T.linear() = Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ()).toRotationMatrix() * T.linear();
    ref.Append(ref.stamps.back() + 0.25, T);
  }
  Trajectory est;
  const Pose3 G = Pose3(Eigen::Translation3d(5.0, -2.0, 1.0) * Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()));
  for (size_t i = 0; i < ref.size(); ++i) {
    Pose3 T = ref.pose(i);
    const double x = T.translation().x();
    T.translation().x() = x <= 10.0 ? x : 10.0 + 0.5 * (x - 10.0);
    est.Append(ref.stamps[i], G * T);
  }
  AssociationOptions a;
  const ScaleDriftResult r = ComputeScaleDrift(ref, est, 1.0, a);
  ASSERT_FALSE(r.ratios.empty());
  EXPECT_EQ(r.ratios.size(), 77u);  // from x = 0 to 19 m every 0.25 m; none from the turn
  EXPECT_NEAR(r.ratios.front(), 1.0, 1e-9);
  EXPECT_NEAR(r.ratios.back(), 0.5, 1e-9);
  EXPECT_NEAR(r.p5, 0.5, 1e-9);
  EXPECT_NEAR(r.p95, 1.0, 1e-9);
  EXPECT_NEAR(r.ratios[r.worst], 0.5, 1e-9);
  EXPECT_GE(r.stamps[r.worst], 10.0 - 1e-9);  // after the change (at 10 m, 10 s)
  for (size_t k = 0; k < r.ratios.size(); ++k) {
    if (r.stamps[k] + 1.0 <= 10.0) {  // wholly before (1 m/s)
      EXPECT_NEAR(r.ratios[k], 1.0, 1e-9) << k;
    } else if (r.stamps[k] >= 10.0) {  // wholly after
      EXPECT_NEAR(r.ratios[k], 0.5, 1e-9) << k;
    } else {  // across the change
      EXPECT_GT(r.ratios[k], 0.5);
      EXPECT_LT(r.ratios[k], 1.0);
    }
  }
  Trajectory twice;
  for (size_t i = 0; i < ref.size(); ++i) {
    Pose3 T = ref.pose(i);
    T.translation() *= 2.0;
    twice.Append(ref.stamps[i], T);
  }
  const ScaleDriftResult t = ComputeScaleDrift(ref, twice, 1.0, a);
  EXPECT_NEAR(t.stats.min, 2.0, 1e-9);
  EXPECT_NEAR(t.stats.max, 2.0, 1e-9);
  EXPECT_THROW(ComputeScaleDrift(ref, est, 50.0, a), InputError);  // the path is 20 m
  EXPECT_THROW(ComputeScaleDrift(ref, est, 0.0, a), InputError);
}

}  // namespace
}  // namespace mhslam::eval
