// Rooms of the semantic layer: the centre geometry (paper eqs. 3 and 5) against
// hand-computed rooms, also moved and turned off the world axes; the room factors'
// Jacobians against numeric differentiation; rooms formed from the dictionary and the
// mapped walls; and a synthetic graph where a corridor's noisy walls become parallel.
#include <random>

#include <ceres/ceres.h>
#include <ceres/sphere_manifold.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/calibration.h"
#include "core/error.h"
#include "core/room_geometry.h"
#include "slam/ba_costs.h"
#include "slam/frame.h"
#include "slam/map.h"
#include "slam/optimizer.h"
#include "slam/rooms.h"
#include "slam/se3.h"
#include "slam/walls.h"
#include "tests/testing.h"
#include "tests/testing_ba.h"

namespace mhslam::slam {
namespace {

using testing::IsNearMatrix;

struct Plane {
  Eigen::Vector3d n;
  double d;
};

// A plane moved by T: n' = R n, d' = d - n'.t.
Plane Moved(const Pose3& T, const Plane& p) {
  const Eigen::Vector3d n = T.linear() * p.n;
  return {n, p.d - n.dot(T.translation())};
}

// Paper eq. 3 as printed, except k for its unit vector in the first term; its planes
// are n'.x = -d' ... written with outward normals, so n' = -n, d' = -d here.
Eigen::Vector3d PaperTwoWallCentre(const Plane& a, const Plane& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d na = -a.n, nb = -b.n;
  const double da = -a.d, db = -b.d;
  const Eigen::Vector3d k = 0.5 * (std::abs(da) * na - std::abs(db) * nb) + std::abs(db) * nb;
  const Eigen::Vector3d k_hat = k.normalized();
  return k + (c - c.dot(k_hat) * k_hat);
}

// A corridor along x between y = 1 (normal -y) and y = -3 (normal +y); a room
// x in [0, 4], y in [-1, 2].
const Plane kNorth{{0, -1, 0}, 1.0}, kSouth{{0, 1, 0}, 3.0};
const Plane kWest{{1, 0, 0}, 0.0}, kEast{{-1, 0, 0}, 4.0}, kLow{{0, 1, 0}, 1.0}, kHigh{{0, -1, 0}, 2.0};

TEST(RoomGeometry, TwoWallCentreIsTheMidpointAtTheMarkers) {
  const Eigen::Vector3d c(5.0, 0.2, 1.4);
  const Eigen::Vector3d centre = TwoWallRoomCentre(kNorth.n, kNorth.d, kSouth.n, kSouth.d, c);
  EXPECT_THAT(centre, IsNearMatrix(Eigen::Vector3d(5.0, -1.0, 1.4), 1e-12));
  EXPECT_THAT(centre, IsNearMatrix(PaperTwoWallCentre(kNorth, kSouth, c), 1e-12));
  // the order of the walls does not matter
  EXPECT_THAT(TwoWallRoomCentre(kSouth.n, kSouth.d, kNorth.n, kNorth.d, c), IsNearMatrix(centre, 1e-12));
}

TEST(RoomGeometry, FourWallCentreIsTheCrossingOfTheMidPlanes) {
  const Eigen::Vector3d c(1.0, 1.0, 1.3);
  EXPECT_THAT(FourWallRoomCentre(kWest.n, kWest.d, kEast.n, kEast.d, kLow.n, kLow.d, kHigh.n, kHigh.d, c),
              IsNearMatrix(Eigen::Vector3d(2.0, 0.5, 1.3), 1e-12));
  // paper eq. 5 (q_x + q_y, axis-aligned walls) is the point at height 0
  EXPECT_THAT(FourWallRoomCentre(kWest.n, kWest.d, kEast.n, kEast.d, kLow.n, kLow.d, kHigh.n, kHigh.d,
                                 Eigen::Vector3d(1.0, 1.0, 0.0)),
              IsNearMatrix(Eigen::Vector3d(2.0, 0.5, 0.0), 1e-12));
}

TEST(RoomGeometry, CentresMoveWithTheRoom) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    Pose3 T = Pose3::Identity();
    T.linear() = ExpSO3(Eigen::Vector3d(u(rng), u(rng), 3.0 * u(rng)));
    T.translation() = Eigen::Vector3d(10 * u(rng), 10 * u(rng), u(rng));
    const Eigen::Vector3d c(1.0, 1.0, 1.3);
    const Plane a = Moved(T, kNorth), b = Moved(T, kSouth);
    EXPECT_THAT(TwoWallRoomCentre(a.n, a.d, b.n, b.d, T * c),
                IsNearMatrix(T * TwoWallRoomCentre(kNorth.n, kNorth.d, kSouth.n, kSouth.d, c), 1e-9));
    const Plane w = Moved(T, kWest), e = Moved(T, kEast), l = Moved(T, kLow), h = Moved(T, kHigh);
    EXPECT_THAT(FourWallRoomCentre(w.n, w.d, e.n, e.d, l.n, l.d, h.n, h.d, T * c),
                IsNearMatrix(T * Eigen::Vector3d(2.0, 0.5, 1.3), 1e-9));
  }
}

TEST(RoomGeometry, NotQuiteParallelWallsGiveThePointEquidistantFromBoth) {
  const Plane a{Eigen::Vector3d(0.03, -1.0, 0.01).normalized(), 1.1}, b{Eigen::Vector3d(-0.02, 1.0, 0.0).normalized(), 2.9};
  const Eigen::Vector3d centre = TwoWallRoomCentre(a.n, a.d, b.n, b.d, Eigen::Vector3d(3.0, 0.0, 1.2));
  EXPECT_NEAR(a.n.dot(centre) + a.d, b.n.dot(centre) + b.d, 1e-12);
  EXPECT_NEAR(a.n.dot(centre) + a.d, 2.0, 0.15);  // half the width
}

// ------------------------------------------------------------------ factors

TEST(RoomCosts, JacobiansMatchNumeric) {
  const Eigen::Vector3d anchor(1.0, 0.4, 1.3);
  std::array<std::array<double, 4>, 4> walls;
  const Plane planes[4] = {Moved(Pose3(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ())), kWest), kEast, kLow, kHigh};
  for (size_t i = 0; i < 4; ++i) {
    const Eigen::Vector3d n = (planes[i].n + Eigen::Vector3d(0.02, -0.01, 0.03) * static_cast<double>(i)).normalized();
    walls[i] = {n.x(), n.y(), n.z(), planes[i].d + 0.05};
  }
  double eta[3] = {2.1, 0.4, 1.1};
  std::unique_ptr<ceres::CostFunction> two(NewTwoWallRoomCost(anchor, 0.02));
  std::vector<double*> two_blocks{eta, walls[0].data(), walls[0].data() + 3, walls[1].data(), walls[1].data() + 3};
  for (size_t b = 0; b < two_blocks.size(); ++b) {
    EXPECT_THAT(AnalyticTangent(*two, two_blocks, b, false), IsNearMatrix(NumericJacobian(*two, two_blocks, b, false), 1e-4))
        << b;
  }
  std::unique_ptr<ceres::CostFunction> four(NewFourWallRoomCost(anchor, 0.02));
  std::vector<double*> four_blocks{eta};
  for (auto& w : walls) {
    four_blocks.push_back(w.data());
    four_blocks.push_back(w.data() + 3);
  }
  for (size_t b = 0; b < four_blocks.size(); ++b) {
    EXPECT_THAT(AnalyticTangent(*four, four_blocks, b, false),
                IsNearMatrix(NumericJacobian(*four, four_blocks, b, false), 1e-4))
        << b;
  }
  const OppositeWallsCost opposite(0.02);
  const PerpendicularWallsCost perpendicular(0.02);
  std::vector<double*> pair{walls[0].data(), walls[2].data()};
  for (size_t b = 0; b < 2; ++b) {
    EXPECT_THAT(AnalyticTangent(opposite, pair, b, false), IsNearMatrix(NumericJacobian(opposite, pair, b, false), 1e-6));
    EXPECT_THAT(AnalyticTangent(perpendicular, pair, b, false),
                IsNearMatrix(NumericJacobian(perpendicular, pair, b, false), 1e-6));
  }
  // a room on its walls' centre has zero residual
  double r[3];
  std::array<double, 4> a{kNorth.n.x(), kNorth.n.y(), kNorth.n.z(), kNorth.d}, b{kSouth.n.x(), kSouth.n.y(), kSouth.n.z(), kSouth.d};
  const Eigen::Vector3d centre = TwoWallRoomCentre(kNorth.n, kNorth.d, kSouth.n, kSouth.d, anchor);
  double at[3] = {centre.x(), centre.y(), centre.z()};
  std::vector<double*> on{at, a.data(), a.data() + 3, b.data(), b.data() + 3};
  two->Evaluate(on.data(), r, nullptr);
  EXPECT_THAT(Eigen::Vector3d(r[0], r[1], r[2]), IsNearMatrix(Eigen::Vector3d::Zero(), 1e-12));
}

// ------------------------------------------------------------------ rooms from the map

// A marker on a plane, its z axis the plane's normal, x horizontal.
Pose3 MarkerOn(const Plane& p, const Eigen::Vector3d& near) {
  Pose3 T = Pose3::Identity();
  const Eigen::Vector3d z = p.n, y = Eigen::Vector3d::UnitZ(), x = y.cross(z);
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = near - (p.n.dot(near) + p.d) * p.n;
  return T;
}

void AddMarker(Map* map, int id, const Plane& p, const Eigen::Vector3d& near) {
  MapMarker& m = map->Marker(id, 0.17);
  m.valid = true;
  m.T_w_m = MarkerOn(p, near);
}

// The markers here have no keyframe views: no observation-quality gate.
WallOptions AnyView() {
  WallOptions o;
  o.min_side_px = 0.0;
  return o;
}

RoomDictionary Dictionary() {
  RoomDictionary d;
  d.rooms.push_back({1, "corridor", RoomKind::kCorridor, {1, 2, 3, 4}});
  d.rooms.push_back({2, "office", RoomKind::kRoom, {10, 11, 12, 13, 14}});
  d.door_markers = {14};
  return d;
}

TEST(Rooms, FormFromTheDictionaryOnceOppositeWallsAreMapped) {
  const RoomDictionary dict = Dictionary();
  Map map;
  AddMarker(&map, 1, kNorth, {2.0, 1.0, 1.5});
  AddMarker(&map, 2, kNorth, {4.0, 1.0, 1.5});
  UpdateWalls(&map, dict, AnyView());
  EXPECT_EQ(UpdateRooms(&map, dict, RoomOptions{}), 0);
  EXPECT_TRUE(map.rooms().empty());  // one side only: no room yet
  AddMarker(&map, 3, kSouth, {3.0, -3.0, 1.1});
  UpdateWalls(&map, dict, AnyView());
  EXPECT_EQ(UpdateRooms(&map, dict, RoomOptions{}), 1);
  ASSERT_EQ(map.rooms().size(), 1u);
  const MapRoom& corridor = map.rooms()[0];
  EXPECT_EQ(corridor.id, 1);
  EXPECT_EQ(corridor.shape, RoomShape::kTwoWall);
  EXPECT_EQ(corridor.sides[0], std::vector<int>{map.WallOfMarker(1)});
  EXPECT_EQ(corridor.sides[1], std::vector<int>{map.WallOfMarker(3)});
  // mid-plane y = -1, at the mean of the three markers
  EXPECT_THAT(corridor.centre, IsNearMatrix(Eigen::Vector3d(3.0, -1.0, (1.5 + 1.5 + 1.1) / 3.0), 1e-9));

  // the office: two opposite walls make a two-wall room, four a four-wall room
  AddMarker(&map, 10, kWest, {0.0, 0.5, 1.2});
  AddMarker(&map, 11, kEast, {4.0, 0.5, 1.2});
  AddMarker(&map, 14, kLow, {2.0, -1.0, 1.0});  // a door marker: no wall, no side
  UpdateWalls(&map, dict, AnyView());
  UpdateRooms(&map, dict, RoomOptions{});
  ASSERT_EQ(map.rooms().size(), 2u);
  EXPECT_EQ(map.rooms()[1].shape, RoomShape::kTwoWall);
  EXPECT_EQ(map.WallOfMarker(14), -1);
  AddMarker(&map, 12, kLow, {1.0, -1.0, 1.4});
  AddMarker(&map, 13, kHigh, {3.0, 2.0, 1.4});
  UpdateWalls(&map, dict, AnyView());
  EXPECT_EQ(UpdateRooms(&map, dict, RoomOptions{}), 1);
  const MapRoom& office = map.rooms()[1];
  EXPECT_EQ(office.shape, RoomShape::kFourWall);
  EXPECT_THAT(office.centre.head<2>(), IsNearMatrix(Eigen::Vector2d(2.0, 0.5), 1e-9));
  // unchanged walls: the node keeps its (refined) centre
  map.rooms()[1].centre.x() += 0.01;
  EXPECT_EQ(UpdateRooms(&map, dict, RoomOptions{}), 0);
  EXPECT_NEAR(map.rooms()[1].centre.x(), 2.01, 1e-12);
}

// With a dictionary a room has one wall a side: a marker of the room placed while the
// map had drifted (30 cm off the plane of its wall's other markers) joins that wall, so
// the marker-to-wall factors can pull the two back into one plane; without one (or
// outside its rooms), 30 cm is a recess or a pillar, another wall.
TEST(Walls, ADriftedMarkerJoinsItsRoomsWall) {
  const RoomDictionary dict = Dictionary();
  // markers a (on the north wall, x = 2) and b (`off` metres off it, x = 3): one wall?
  auto one_wall = [](int a, int b, double off, const std::optional<RoomDictionary>& rooms) {
    Map map;
    AddMarker(&map, a, kNorth, {2.0, 1.0, 1.5});
    AddMarker(&map, b, Plane{kNorth.n, kNorth.d + off}, {3.0, 1.0, 1.5});
    UpdateWalls(&map, rooms, AnyView());
    return map.WallOfMarker(a) == map.WallOfMarker(b);
  };
  EXPECT_TRUE(one_wall(1, 2, 0.3, dict));
  EXPECT_FALSE(one_wall(1, 2, 0.3, std::nullopt));
  EXPECT_FALSE(one_wall(20, 21, 0.3, dict));  // in none of the dictionary's rooms: no room to say so
  EXPECT_FALSE(one_wall(1, 2, 0.6, dict));    // farther than room_max_offset_m: a wall of its own
}

// A marker placed while the map had drifted far (60 cm off its wall) starts a wall of
// its own; once the adjustment has brought it back, the two walls are one again, and
// the room's side with them. Walls that only look alike stay apart: parallel but 30 cm
// apart without a dictionary, or of another room.
TEST(Walls, WallsThatAgreeAfterRefinementMerge) {
  const RoomDictionary dict = Dictionary();
  Map map;
  AddMarker(&map, 1, kNorth, {2.0, 1.0, 1.5});
  AddMarker(&map, 2, Plane{kNorth.n, kNorth.d + 0.6}, {5.0, 1.0, 1.5});
  AddMarker(&map, 3, kSouth, {3.0, -3.0, 1.1});
  UpdateWalls(&map, dict, AnyView());
  UpdateRooms(&map, dict, RoomOptions{});
  ASSERT_NE(map.WallOfMarker(1), map.WallOfMarker(2));
  ASSERT_EQ(map.rooms().size(), 1u);
  EXPECT_EQ(map.rooms()[0].sides[0].size(), 2u);  // both north walls on one side
  // the adjustment moves the marker and its wall
  map.Marker(2, 0.17).T_w_m = MarkerOn(Plane{kNorth.n, kNorth.d + 0.02}, {5.0, 1.0, 1.5});
  FitWall(map, &map.walls()[static_cast<size_t>(map.WallOfMarker(2))]);
  EXPECT_EQ(UpdateWalls(&map, dict, AnyView()), 1);
  EXPECT_EQ(map.WallOfMarker(1), map.WallOfMarker(2));
  const MapWall& north = map.walls()[static_cast<size_t>(map.WallOfMarker(1))];
  EXPECT_EQ(north.markers, (std::vector<int>{1, 2}));
  EXPECT_NEAR(north.d, kNorth.d + 0.01, 1e-9);  // the fit to both
  EXPECT_EQ(UpdateRooms(&map, dict, RoomOptions{}), 1);
  EXPECT_EQ(map.rooms()[0].sides[0], std::vector<int>{north.id});
  int non_empty = 0;
  for (const MapWall& w : map.walls()) non_empty += w.markers.empty() ? 0 : 1;
  EXPECT_EQ(non_empty, 2);

  // 30 cm apart (a recess, a pillar): two walls
  Map apart;
  AddMarker(&apart, 1, kNorth, {2.0, 1.0, 1.5});
  AddMarker(&apart, 2, Plane{kNorth.n, kNorth.d + 0.3}, {3.0, 1.3, 1.5});
  UpdateWalls(&apart, std::nullopt, AnyView());
  UpdateWalls(&apart, std::nullopt, AnyView());
  EXPECT_NE(apart.WallOfMarker(1), apart.WallOfMarker(2));
  // coplanar, but the dictionary puts them in different rooms: two walls
  Map rooms;
  AddMarker(&rooms, 1, kWest, {0.0, -3.0, 1.5});
  AddMarker(&rooms, 10, kWest, {0.0, 0.5, 1.5});
  UpdateWalls(&rooms, dict, AnyView());
  EXPECT_NE(rooms.WallOfMarker(1), rooms.WallOfMarker(10));
  // without a dictionary, coplanar markers beyond max_gap_m of each other stay apart
  Map far;
  AddMarker(&far, 1, kNorth, {0.0, 1.0, 1.5});
  AddMarker(&far, 2, Plane{kNorth.n, kNorth.d + 0.15}, {3.0, 1.0, 1.5});
  UpdateWalls(&far, std::nullopt, AnyView());
  far.Marker(2, 0.17).T_w_m = MarkerOn(kNorth, {6.0, 1.0, 1.5});  // refined, and 6 m away
  FitWall(far, &far.walls()[static_cast<size_t>(far.WallOfMarker(2))]);
  UpdateWalls(&far, std::nullopt, AnyView());
  EXPECT_NE(far.WallOfMarker(1), far.WallOfMarker(2));
}

TEST(WallCosts, PointOnWallJacobiansMatchNumeric) {
  double X[3] = {0.4, 1.03, 1.7}, normal[3], d[1] = {1.0};
  const Eigen::Vector3d n = Eigen::Vector3d(0.05, -1.0, 0.02).normalized();
  std::copy(n.data(), n.data() + 3, normal);
  const PointOnWallCost cost(0.02);
  std::vector<double*> blocks{X, normal, d};
  for (size_t b = 0; b < 3; ++b) {
    EXPECT_THAT(AnalyticTangent(cost, blocks, b, false), IsNearMatrix(NumericJacobian(cost, blocks, b, false), 1e-6)) << b;
  }
  // the residual is the signed distance to the plane over sigma; zero on it
  double r = 0.0;
  cost.Evaluate(blocks.data(), &r, nullptr);
  EXPECT_NEAR(r, (n.dot(Eigen::Vector3d(X[0], X[1], X[2])) + d[0]) / 0.02, 1e-12);
  const Eigen::Vector3d on = Eigen::Vector3d(X[0], X[1], X[2]) - (r * 0.02) * n;
  std::copy(on.data(), on.data() + 3, X);
  cost.Evaluate(blocks.data(), &r, nullptr);
  EXPECT_NEAR(r, 0.0, 1e-12);
}

// Points on the corridor's north wall (y = 1) seen from 2 m by three cameras 10 cm
// apart (the first held), with 1 px noise: triangulated depth scatters by centimetres. The
// point-on-wall factors put them back on the marker's wall; a point 30 cm in front of
// it (a fitting on the wall) is not taken, and the run is the same without them
// except for the points on the wall.
TEST(Walls, PointOnWallFactorsHoldTheWallsPointsOnItsPlane) {
  const CameraCalibration calib;
  const PinholeCamera cam(calib);
  const ScalePyramid pyramid(8, 1.2);
  auto run = [&](bool point_on_wall, LocalBaStats* stats) {
    std::mt19937 rng(11);
    std::normal_distribution<double> px(0.0, 1.0);
    std::uniform_real_distribution<double> along(-1.0, 1.0), up(0.4, 2.2);
    Map map;
    std::vector<Pose3> T_c_w;
    for (double x : {-0.1, 0.0, 0.1}) {
      Pose3 T_w_c = Pose3::Identity();
      T_w_c.linear() << 1, 0, 0, 0, 0, 1, 0, -1, 0;  // camera z along world +y, image down = -z
      T_w_c.translation() = Eigen::Vector3d(x, -1.0, 1.3);
      KeyFrame& kf = map.AddKeyFrame();
      kf.T_c_w = T_w_c.inverse();
      T_c_w.push_back(kf.T_c_w);
    }
    // the marker: seen by every keyframe, corners exact
    AddMarker(&map, 1, kNorth, {0.0, 1.0, 1.3});
    MapMarker& marker = map.Marker(1, 0.17);
    for (int k = 0; k < 3; ++k) {
      MarkerObservation o;
      o.id = 1;
      const auto corners = MarkerCorners(0.17);
      for (size_t c = 0; c < 4; ++c) o.corners_px[c] = o.corners_undistorted[c] = cam.Project(T_c_w[k] * (marker.T_w_m * corners[c]));
      o.side_px = 50.0;
      map.keyframe(k).features.markers.push_back(o);
      marker.observations.push_back({k, 0});
    }
    // 60 points on the wall and 5 on a fitting 30 cm in front of it
    std::vector<Eigen::Vector3d> truth;
    for (int i = 0; i < 65; ++i) truth.emplace_back(along(rng), i < 60 ? 1.0 : 0.7, up(rng));
    for (const Eigen::Vector3d& X : truth) {
      // noisy views, and the start from them: the midpoint of the outer two rays' closest approach
      std::vector<Eigen::Vector2d> uv;
      for (int k = 0; k < 3; ++k) uv.push_back(cam.Project(T_c_w[k] * X) + Eigen::Vector2d(px(rng), px(rng)));
      const double depth = (T_c_w[1] * X).z() * (1.0 + 0.01 * px(rng));
      const Eigen::Vector3d ray((uv[1].x() - cam.cx) / cam.fx, (uv[1].y() - cam.cy) / cam.fy, 1.0);
      MapPoint& mp = map.AddPoint(T_c_w[1].inverse() * (depth * ray));
      for (int k = 0; k < 3; ++k) {
        FrameFeatures& f = map.keyframe(k).features;
        f.points.push_back(uv[static_cast<size_t>(k)]);
        f.octave.push_back(0);
        f.angle.push_back(0.0f);
        f.descriptors.push_back({});
        map.keyframe(k).point_of.push_back(mp.id);
        mp.observations[k] = static_cast<int>(f.points.size()) - 1;
      }
    }
    UpdateWalls(&map, std::nullopt, AnyView());
    LocalBaOptions o;
    o.walls = true;
    o.point_on_wall = point_on_wall;
    *stats = GlobalBundleAdjustment(&map, cam, pyramid, o);
    std::vector<double> off;
    for (int p = 0; p < 65; ++p) off.push_back(map.point(p).position.y() - truth[static_cast<size_t>(p)].y());
    return off;
  };
  LocalBaStats without_stats, with_stats;
  const std::vector<double> without = run(false, &without_stats), with = run(true, &with_stats);
  EXPECT_EQ(without_stats.point_wall_factors, 0);
  EXPECT_GE(with_stats.point_wall_factors, 55);  // the wall's points within 5 cm of its plane ...
  EXPECT_LE(with_stats.point_wall_factors, 60);  // ... and not the fitting's
  // How far the wall's points are off one plane (their spread about their mean offset:
  // the free cameras may shift the whole structure, alike in both runs), and where the
  // fitting is against them.
  auto mean = [](const std::vector<double>& v, size_t from, size_t to) {
    double s = 0.0;
    for (size_t i = from; i < to; ++i) s += v[i];
    return s / static_cast<double>(to - from);
  };
  auto spread = [&](const std::vector<double>& v) {
    const double m = mean(v, 0, 60);
    double s = 0.0;
    for (size_t i = 0; i < 60; ++i) s += (v[i] - m) * (v[i] - m);
    return std::sqrt(s / 60.0);
  };
  RecordProperty("wall_points_spread_mm_without", std::to_string(1e3 * spread(without)));
  RecordProperty("wall_points_spread_mm_with", std::to_string(1e3 * spread(with)));
  EXPECT_GT(spread(without), 0.01);                  // reprojection alone: centimetres off
  // one plane, as far as the factor's sigma (2 cm) against the views' depth noise allows
  // (fused, about 0.37 of it here)
  EXPECT_LT(spread(with), 0.5 * spread(without));
  EXPECT_NEAR(mean(with, 60, 65) - mean(with, 0, 60), mean(without, 60, 65) - mean(without, 0, 60), 0.01);
}

TEST(Rooms, NoDictionaryNoRoomsAndBadOptionsAreErrors) {
  Map map;
  AddMarker(&map, 1, kNorth, {2.0, 1.0, 1.5});
  AddMarker(&map, 3, kSouth, {3.0, -3.0, 1.1});
  UpdateWalls(&map, std::nullopt, AnyView());
  EXPECT_EQ(map.walls().size(), 2u);
  EXPECT_EQ(UpdateRooms(&map, RoomDictionary{}, RoomOptions{}), 0);
  EXPECT_TRUE(map.rooms().empty());
  RoomOptions bad;
  bad.max_side_angle_deg = 60.0;
  EXPECT_THROW(bad.Check(), mhslam::InputError);
  bad = RoomOptions{};
  bad.sigma_centre_m = 0.0;
  EXPECT_THROW(bad.Check(), mhslam::InputError);
}

// ------------------------------------------------------------------ a corridor graph

// Markers on both walls of a corridor seen with pixel noise by fixed cameras: each
// wall's plane, fitted through its markers, tilts; the room (opposite walls parallel,
// the node at their centre) makes them parallel and keeps the centre.
TEST(RoomCosts, NoisyCorridorWallsBecomeParallel) {
  const PinholeCamera cam(CameraCalibration{});
  std::vector<Pose3> cams;  // T_c_w, looking at either wall
  for (double x : {-0.6, 0.0, 0.6}) {
    for (int side = 0; side < 2; ++side) {
      Pose3 T_w_c = Pose3::Identity();
      const double s = side == 0 ? 1.0 : -1.0;
      T_w_c.linear() << s, 0, 0, 0, 0, s, 0, -1, 0;
      T_w_c.translation() = Eigen::Vector3d(x, -1.0, 1.3);
      cams.push_back(T_w_c.inverse());
    }
  }
  struct TrueMarker {
    Pose3 T;
    int wall, cam_side;
  };
  std::vector<TrueMarker> truth;
  for (int i = 0; i < 3; ++i) {
    truth.push_back({MarkerOn(kNorth, {-0.8 + 0.8 * i, 1.0, 1.2 + 0.05 * i}), 0, 0});
    truth.push_back({MarkerOn(kSouth, {-0.7 + 0.7 * i, -3.0, 1.3 - 0.05 * i}), 1, 1});
  }
  const Eigen::Vector3d anchor(0.0, -1.0, 1.25);
  auto solve = [&](bool room, Eigen::Vector3d* centre) {
    std::mt19937 noise(11);
    std::normal_distribution<double> px(0.0, 1.5);
    ceres::Problem::Options popts;
    popts.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(popts);
    PoseManifold manifold;
    ceres::SphereManifold<3> sphere;
    std::vector<std::array<double, 7>> cam_p(cams.size()), mk_p(truth.size());
    for (size_t c = 0; c < cams.size(); ++c) {
      PoseToParams(cams[c], cam_p[c].data());
      problem.AddParameterBlock(cam_p[c].data(), 7, &manifold);
      problem.SetParameterBlockConstant(cam_p[c].data());
    }
    std::array<std::array<double, 4>, 2> walls{{{0.03, -1.0, 0.0, 1.05}, {0.0, 1.0, 0.02, 2.95}}};
    for (auto& w : walls) {
      Eigen::Map<Eigen::Vector3d>(w.data()).normalize();
      problem.AddParameterBlock(w.data(), 3, &sphere);
    }
    for (size_t m = 0; m < truth.size(); ++m) {
      PoseToParams(truth[m].T, mk_p[m].data());
      problem.AddParameterBlock(mk_p[m].data(), 7, &manifold);
      for (size_t c = static_cast<size_t>(truth[m].cam_side); c < cams.size(); c += 2) {
        std::array<Eigen::Vector2d, 4> obs;
        const auto corners = MarkerCorners(0.17);
        for (size_t k = 0; k < 4; ++k) {
          obs[k] = cam.Project(cams[c] * (truth[m].T * corners[k])) + Eigen::Vector2d(px(noise), px(noise));
        }
        problem.AddResidualBlock(new MarkerReprojectionCost(obs, 0.17, 0.8, cam.fx, cam.fy, cam.cx, cam.cy), nullptr,
                                 cam_p[c].data(), mk_p[m].data());
      }
      double* W = walls[static_cast<size_t>(truth[m].wall)].data();
      problem.AddResidualBlock(new MarkerOnWallCost(M_PI / 180.0, 0.01), nullptr, mk_p[m].data(), W, W + 3);
    }
    double eta[3] = {anchor.x(), anchor.y() + 0.1, anchor.z()};
    if (room) {
      problem.AddResidualBlock(NewTwoWallRoomCost(anchor, 0.02), nullptr, eta, walls[0].data(), walls[0].data() + 3,
                               walls[1].data(), walls[1].data() + 3);
      problem.AddResidualBlock(new OppositeWallsCost(M_PI / 180.0), nullptr, walls[0].data(), walls[1].data());
    }
    ceres::Solver::Options o;
    o.linear_solver_type = ceres::DENSE_QR;
    o.max_num_iterations = 50;
    ceres::Solver::Summary summary;
    ceres::Solve(o, &problem, &summary);
    *centre = Eigen::Vector3d(eta[0], eta[1], eta[2]);
    const Eigen::Vector3d na(walls[0][0], walls[0][1], walls[0][2]), nb(walls[1][0], walls[1][1], walls[1][2]);
    return std::acos(std::clamp(-na.dot(nb), -1.0, 1.0)) * 180.0 / M_PI;
  };
  Eigen::Vector3d centre0, centre1;
  const double apart0 = solve(false, &centre0);
  const double apart1 = solve(true, &centre1);
  RecordProperty("walls_off_parallel_deg_without", std::to_string(apart0));
  RecordProperty("walls_off_parallel_deg_with", std::to_string(apart1));
  EXPECT_GT(apart0, 0.3);           // the noise tilts the walls apart
  EXPECT_LT(apart1, 0.5 * apart0);  // the room makes them (more) parallel
  // the node sits at the corridor's centre line, at the anchor
  EXPECT_THAT(centre1, IsNearMatrix(TwoWallRoomCentre(kNorth.n, kNorth.d, kSouth.n, kSouth.d, anchor), 0.03));
}

}  // namespace
}  // namespace mhslam::slam
