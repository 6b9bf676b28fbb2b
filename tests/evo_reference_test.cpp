// Figures published for evo and the TUM RGB-D tools on fr2_desk
// (../shared/testdata/README.md): mhslam must reproduce them.
#include "core/trajectory_io.h"
#include "eval/pose_error.h"
#include "tests/testing.h"

namespace mhslam::eval {
namespace {

using testing::RequireTestdata;
using testing::TestdataPath;

constexpr double kTol = 5e-7;

class Fr2Desk : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!RequireTestdata("trajectories/fr2_desk_groundtruth.txt")) GTEST_SKIP();
    gt_ = ReadTrajectory(TestdataPath("trajectories/fr2_desk_groundtruth.txt"));
    orb_ = ReadTrajectory(TestdataPath("trajectories/fr2_desk_ORB.txt"));
    kf_mono_ = ReadTrajectory(TestdataPath("trajectories/fr2_desk_ORB_kf_mono.txt"));
  }
  Trajectory gt_, orb_, kf_mono_;
};

TEST_F(Fr2Desk, EvoApeSe3MatchesPublishedFigures) {
  AteOptions o;  // nearest stamps within 0.01 s, SE(3) Umeyama, translation part
  const AteResult r = ComputeAte(gt_, orb_, o);
  EXPECT_EQ(r.stats.count, 2174u);
  EXPECT_NEAR(r.stats.rmse, 0.008119, kTol);
  EXPECT_NEAR(r.stats.mean, 0.007492, kTol);
  EXPECT_NEAR(r.stats.median, 0.007415, kTol);
  EXPECT_NEAR(r.stats.std, 0.003129, kTol);
  EXPECT_NEAR(r.stats.min, 0.000350, kTol);
  EXPECT_NEAR(r.stats.max, 0.024300, kTol);
  EXPECT_NEAR(r.stats.sse, 0.143305, kTol);
  EXPECT_EQ(r.alignment.scale, 1.0);
}

TEST_F(Fr2Desk, TumEvaluateAteOneToOneMatchesPublishedFigures) {
  AteOptions o;
  o.association.method = AssociationMethod::kOneToOne;  // 0.02 s, greedy
  const AteResult r = ComputeAte(gt_, orb_, o);
  EXPECT_EQ(r.stats.count, 2223u);
  EXPECT_NEAR(r.stats.rmse, 0.008144, kTol);
  EXPECT_NEAR(r.stats.mean, 0.007514, kTol);
  EXPECT_NEAR(r.stats.median, 0.007432, kTol);
  EXPECT_NEAR(r.stats.std, 0.003140, kTol);
  EXPECT_NEAR(r.stats.min, 0.000332, kTol);
  EXPECT_NEAR(r.stats.max, 0.024329, kTol);
}

TEST_F(Fr2Desk, Sim3ScaleOfMonocularKeyframes) {
  AteOptions o;
  o.alignment = AlignmentMode::kSim3;
  const AteResult r = ComputeAte(gt_, kf_mono_, o);
  EXPECT_NEAR(r.alignment.scale, 2.2280217535893287, 1e-6);
  // the scale-only correction uses the same Umeyama scale
  o.alignment = AlignmentMode::kScale;
  EXPECT_NEAR(ComputeAte(gt_, kf_mono_, o).alignment.scale, 2.2280217535893287, 1e-6);
}

TEST_F(Fr2Desk, AlignedEstimateRoundTripsThroughTum) {
  const AteResult r = ComputeAte(gt_, orb_, AteOptions{});
  testing::TempDir tmp;
  WriteTrajectory(tmp.File("aligned.txt"), r.est_aligned, TrajectoryFormat::kTum);
  AteOptions none;
  none.alignment = AlignmentMode::kNone;
  const AteResult again = ComputeAte(gt_, ReadTrajectory(tmp.File("aligned.txt")), none);
  EXPECT_EQ(again.stats.count, r.stats.count);
  EXPECT_NEAR(again.stats.rmse, r.stats.rmse, 1e-12);
}

}  // namespace
}  // namespace mhslam::eval
