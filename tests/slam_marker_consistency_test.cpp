// Markers against a camera pose in the map (slam/marker_consistency.h): a mapped marker
// squarely in view must be detected, and no detection may stand where the map holds a
// marker of another id. Hand-placed markers in front of a camera at the origin.
#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/calibration.h"
#include "slam/frame.h"
#include "slam/map.h"
#include "slam/marker_consistency.h"
#include "tests/testing.h"

namespace mhslam::slam {
namespace {

using ::testing::ElementsAre;
using ::testing::IsEmpty;
using ::testing::Pair;

constexpr double kSize = 0.17;

// A marker at `centre` whose face (its z axis) points along `facing` (world), upright
// (its y axis towards -world y, as in an image).
Pose3 MarkerPose(const Eigen::Vector3d& centre, const Eigen::Vector3d& facing) {
  const Eigen::Vector3d z = facing.normalized();
  const Eigen::Vector3d x = Eigen::Vector3d::UnitY().cross(z).normalized();
  Pose3 T = Pose3::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = z.cross(x);
  T.linear().col(2) = z;
  T.translation() = centre;
  return T;
}

void AddMarker(Map* map, int id, const Pose3& T_w_m) {
  MapMarker& m = map->Marker(id, kSize);
  m.valid = true;
  m.T_w_m = T_w_m;
}

// What a detector reports for a marker at T_c_m (both IPPE solutions the true one).
MarkerObservation Detection(int id, const Pose3& T_c_m) {
  MarkerObservation d;
  d.id = id;
  d.T_c_m = {T_c_m, T_c_m};
  return d;
}

class MarkerConsistencyTest : public ::testing::Test {
 protected:
  const PinholeCamera cam{CameraCalibration{}};
  const Pose3 T_c_w = Pose3::Identity();  // the camera at the origin, looking along +z
  const Eigen::Vector3d towards_camera{0.0, 0.0, -1.0};
  Map map;
};

TEST_F(MarkerConsistencyTest, AMappedMarkerDetectedWhereTheMapHoldsItAgrees) {
  const Pose3 m1 = MarkerPose({0.1, 0.0, 2.0}, towards_camera);
  AddMarker(&map, 1, m1);
  const MarkerConsistency c = CheckMarkers(map, cam, {Detection(1, m1)}, T_c_w);
  EXPECT_FALSE(c.Contradicts());
}

TEST_F(MarkerConsistencyTest, AnotherIdWhereTheMapHoldsAMarkerIsForeign) {
  // The look-alike room: its marker 17 where the map's room has marker 1 (a few cm off,
  // the map's drift).
  AddMarker(&map, 1, MarkerPose({0.1, 0.0, 2.0}, towards_camera));
  const MarkerConsistency c = CheckMarkers(map, cam, {Detection(17, MarkerPose({0.13, 0.02, 2.05}, towards_camera))}, T_c_w);
  EXPECT_THAT(c.foreign, ElementsAre(Pair(17, 1)));
  EXPECT_THAT(c.missing, ElementsAre(1));  // marker 1 itself is not seen either
  EXPECT_TRUE(c.Contradicts());
}

TEST_F(MarkerConsistencyTest, NeighboursAndTheOtherSideOfAWallAreNotForeign) {
  AddMarker(&map, 1, MarkerPose({0.0, 0.0, 2.0}, towards_camera));
  // marker 2 beside marker 1 (0.4 m apart), both detected
  const Pose3 m2 = MarkerPose({0.4, 0.0, 2.0}, towards_camera);
  EXPECT_FALSE(CheckMarkers(map, cam, {Detection(1, MarkerPose({0.0, 0.0, 2.0}, towards_camera)), Detection(2, m2)}, T_c_w)
                   .Contradicts());
  // a marker at the same place facing the other way (the back of a thin wall: the map's
  // marker 3 is seen from behind, so not expected in view either)
  Map back;
  AddMarker(&back, 3, MarkerPose({0.0, 0.0, 2.0}, -towards_camera));
  EXPECT_FALSE(CheckMarkers(back, cam, {Detection(4, MarkerPose({0.0, 0.0, 2.02}, towards_camera))}, T_c_w).Contradicts());
}

TEST_F(MarkerConsistencyTest, AMarkerSquarelyInViewAndNotDetectedIsMissing) {
  AddMarker(&map, 1, MarkerPose({0.0, 0.0, 2.0}, towards_camera));  // 52 px wide
  EXPECT_THAT(CheckMarkers(map, cam, {}, T_c_w).missing, ElementsAre(1));
  // Seen from another pose, the same marker is out of view.
  Pose3 turned = Pose3::Identity();
  turned.linear() = Eigen::AngleAxisd(M_PI / 2.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  EXPECT_THAT(CheckMarkers(map, cam, {}, turned).missing, IsEmpty());
}

TEST_F(MarkerConsistencyTest, SmallOffEdgeOrObliqueMarkersAreNotExpected) {
  AddMarker(&map, 1, MarkerPose({0.0, 0.0, 4.0}, towards_camera));    // 26 px: may be missed
  AddMarker(&map, 2, MarkerPose({1.0, 0.0, 2.0}, towards_camera));    // x = 620 px: off the edge
  AddMarker(&map, 3, MarkerPose({0.0, 0.2, 1.5}, Eigen::Vector3d(-1.0, 0.0, -0.3)));  // 73 deg off its face
  AddMarker(&map, 4, MarkerPose({0.0, 0.0, 1.5}, -towards_camera));   // from behind
  EXPECT_THAT(CheckMarkers(map, cam, {}, T_c_w).missing, IsEmpty());
  // Marker 1 closer: expected.
  Pose3 closer = Pose3::Identity();
  closer.translation() = Eigen::Vector3d(0.0, 0.0, -2.0);  // T_c_w: the camera 2 m nearer
  EXPECT_THAT(CheckMarkers(map, cam, {}, closer).missing, ElementsAre(1));
}

// A view's turn against the map: nil for the true pose (whichever IPPE solution holds
// it), the map's turn when the map has turned under the camera, and the nearer of the
// two solutions when only the flipped one is off.
TEST_F(MarkerConsistencyTest, AViewIsTurnedAgainstAMapThatTurned) {
  const Pose3 m1 = MarkerPose({0.1, 0.0, 2.0}, towards_camera);
  const double deg = M_PI / 180.0;
  EXPECT_NEAR(MarkerTurnAgainstMap(Detection(1, m1), T_c_w, m1), 0.0, 1e-9);
  // The map turned 15 deg about the vertical under the camera: its marker too.
  Pose3 turn = Pose3::Identity();
  turn.linear() = Eigen::AngleAxisd(15.0 * deg, Eigen::Vector3d::UnitY()).toRotationMatrix();
  EXPECT_NEAR(MarkerTurnAgainstMap(Detection(1, m1), T_c_w, turn * m1), 15.0 * deg, 1e-9);
  // A view whose flipped solution is 30 deg off: the nearer one counts.
  MarkerObservation ambiguous = Detection(1, m1);
  ambiguous.T_c_m[1].linear() = Eigen::AngleAxisd(30.0 * deg, Eigen::Vector3d::UnitX()).toRotationMatrix() * m1.linear();
  EXPECT_NEAR(MarkerTurnAgainstMap(ambiguous, T_c_w, m1), 0.0, 1e-9);
  std::swap(ambiguous.T_c_m[0], ambiguous.T_c_m[1]);
  EXPECT_NEAR(MarkerTurnAgainstMap(ambiguous, T_c_w, m1), 0.0, 1e-9);
  EXPECT_NEAR(MarkerTurnAgainstMap(ambiguous, T_c_w, turn * m1), 15.0 * deg, 1e-9);
}

}  // namespace
}  // namespace mhslam::slam
