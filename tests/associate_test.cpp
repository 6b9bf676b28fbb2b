#include "eval/associate.h"

#include "core/error.h"
#include "tests/testing.h"

namespace mhslam::eval {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

Trajectory FromStamps(const std::vector<double>& stamps) {
  Trajectory t;
  for (double s : stamps) t.Append(s, Pose3::Identity());
  return t;
}

TEST(AssociateNearest, MatchesShorterToNearestOfLongerInclusive) {
  const Trajectory ref = FromStamps({0.0, 0.01, 0.02, 0.03, 0.04, 0.05});
  const Trajectory est = FromStamps({0.011, 0.0299, 0.5});
  AssociationOptions o;  // nearest, 0.01 s
  const Association a = AssociateByTime(ref, est, o);
  EXPECT_THAT(a.ref_indices, ElementsAre(1, 3));
  EXPECT_THAT(a.est_indices, ElementsAre(0, 1));
  // the max difference is inclusive, as evo's <=
  o.t_max_diff = 0.5 - 0.05;
  EXPECT_EQ(AssociateByTime(ref, est, o).size(), 3u);
}

TEST(AssociateNearest, TiesGoToTheEarlierStampAsArgmin) {
  const Trajectory ref = FromStamps({1.0, 2.0, 3.0, 4.0});
  const Trajectory est = FromStamps({2.5});
  AssociationOptions o;
  o.t_max_diff = 0.5;
  const Association a = AssociateByTime(ref, est, o);
  EXPECT_THAT(a.ref_indices, ElementsAre(1));
}

TEST(AssociateNearest, OffsetShiftsTheEstimate) {
  const Trajectory ref = FromStamps({10.0, 10.1, 10.2});
  const Trajectory est = FromStamps({0.0, 0.1, 0.2, 0.3});
  AssociationOptions o;
  EXPECT_THROW(AssociateByTime(ref, est, o), InputError);
  o.t_offset = 10.0;
  const Association a = AssociateByTime(ref, est, o);
  EXPECT_THAT(a.ref_indices, ElementsAre(0, 1, 2));
  EXPECT_THAT(a.est_indices, ElementsAre(0, 1, 2));
}

TEST(AssociateOneToOne, GreedyByDifferenceStrictBound) {
  // est 0.015 is nearest to ref 0.01 and 0.02 alike; ref 0.02 pairs with est 0.021 first.
  const Trajectory ref = FromStamps({0.0, 0.01, 0.02});
  const Trajectory est = FromStamps({0.001, 0.015, 0.021});
  AssociationOptions o;
  o.method = AssociationMethod::kOneToOne;
  const Association a = AssociateByTime(ref, est, o);
  EXPECT_THAT(a.ref_indices, ElementsAre(0, 1, 2));
  EXPECT_THAT(a.est_indices, ElementsAre(0, 1, 2));
  // strict: a difference equal to the bound does not match (TUM's "<")
  o.t_max_diff = 0.5;
  EXPECT_THROW(AssociateByTime(FromStamps({0.0}), FromStamps({0.5}), o), InputError);
  o.t_max_diff = 0.5000001;
  EXPECT_EQ(AssociateByTime(FromStamps({0.0}), FromStamps({0.5}), o).size(), 1u);
}

TEST(AssociateOneToOne, EachStampUsedOnce) {
  const Trajectory ref = FromStamps({0.0, 0.004});
  const Trajectory est = FromStamps({0.002});
  AssociationOptions o;
  o.method = AssociationMethod::kOneToOne;
  EXPECT_EQ(AssociateByTime(ref, est, o).size(), 1u);
  o.method = AssociationMethod::kNearest;  // evo pairs the single estimate once too
  EXPECT_EQ(AssociateByTime(ref, est, o).size(), 1u);
}

TEST(Associate, NoMatchPrintsBothRangesAndHintsAtNanoseconds) {
  const Trajectory ref = FromStamps({1403636579.0, 1403636580.0});
  const Trajectory est = FromStamps({1403636579000000000.0, 1403636580000000000.0});
  try {
    AssociateByTime(ref, est, {}, "gt.txt", "est.txt");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("gt.txt [1403636579, 1403636580] s"));
    EXPECT_THAT(e.what(), HasSubstr("est.txt"));
    EXPECT_THAT(e.what(), HasSubstr("nanoseconds"));
    EXPECT_THAT(e.what(), HasSubstr("--t-offset"));
  }
}

TEST(Associate, ByIndexNeedsEqualLengths) {
  Trajectory a, b;
  for (int i = 0; i < 4; ++i) a.Append(Pose3::Identity());
  for (int i = 0; i < 3; ++i) b.Append(Pose3::Identity());
  EXPECT_THROW(Associate(a, b, {}), InputError);
  b.Append(Pose3::Identity());
  EXPECT_EQ(Associate(a, b, {}).size(), 4u);
}

}  // namespace
}  // namespace mhslam::eval
