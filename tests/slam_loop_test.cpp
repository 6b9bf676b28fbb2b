// Loop correction pieces on known truth: a drifted chain of keyframes pulled back by
// a loop prior through the pose graph, the essential graph's edges, points and markers
// carried rigidly with their keyframes, and the global adjustment taking a shrunk map
// back to the markers' scale, and a local adjustment of a keyframe without points
// keeping the markers where they are.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "core/calibration.h"
#include "slam/frame.h"
#include "slam/map.h"
#include "slam/optimizer.h"
#include "slam/pose_graph.h"
#include "slam/se3.h"

namespace mhslam::slam {
namespace {

// A square walk of `n` keyframes (truth T_c_w); the estimate drifts in yaw and in
// length a little each step (as a monocular odometry does).
struct Walk {
  std::vector<Pose3> truth, drifted;
};

Walk SquareWalk(int n, double yaw_drift_deg, double scale_drift) {
  Walk w;
  Pose3 T_w_c_true = Pose3::Identity(), T_w_c_est = Pose3::Identity();
  const double step = 0.5;
  for (int k = 0; k < n; ++k) {
    w.truth.push_back(T_w_c_true.inverse());
    w.drifted.push_back(T_w_c_est.inverse());
    // forward along the camera's x, turning 90 deg at each corner (every n/4 steps)
    Pose3 d = Pose3::Identity();
    d.translation() = Eigen::Vector3d(step, 0, 0);
    if ((k + 1) % (n / 4) == 0) d.linear() = ExpSO3(Eigen::Vector3d(0, M_PI / 2, 0));
    T_w_c_true = T_w_c_true * d;
    Pose3 de = d;
    de.translation() *= 1.0 + scale_drift;
    de.linear() = ExpSO3(Eigen::Vector3d(0, yaw_drift_deg * M_PI / 180.0, 0)) * de.linear();
    T_w_c_est = T_w_c_est * de;
  }
  return w;
}

// Keyframe k sees map point mp at pixel uv (finest level).
void AddPointView(Map* map, int k, MapPoint* mp, const Eigen::Vector2d& uv) {
  KeyFrame& kf = map->keyframe(k);
  kf.features.points.push_back(uv);
  kf.features.octave.push_back(0);
  kf.features.angle.push_back(0.0f);
  kf.features.descriptors.push_back({});
  kf.point_of.push_back(mp->id);
  mp->observations[k] = static_cast<int>(kf.features.points.size()) - 1;
}

double CentreError(const Pose3& a, const Pose3& b) {
  return (a.inverse().translation() - b.inverse().translation()).norm();
}

TEST(PoseGraph, ALoopPriorPullsADriftedChainBackAndKeepsTheFixedPart) {
  const int n = 40;
  const Walk w = SquareWalk(n, 0.4, 0.01);
  Map map;
  for (int k = 0; k < n; ++k) map.AddKeyFrame().T_c_w = w.drifted[static_cast<size_t>(k)];
  const std::vector<PoseGraphEdge> edges = EssentialGraph(map);
  ASSERT_EQ(edges.size(), static_cast<size_t>(n - 1));  // the chain alone (no covisibility)
  const double end_before = CentreError(map.keyframe(n - 1).T_c_w, w.truth.back());
  const double mid_before = CentreError(map.keyframe(n / 2).T_c_w, w.truth[n / 2]);
  ASSERT_GT(end_before, 0.3);  // the drift to be corrected
  // The loop: the last keyframe re-observes a marker of the first ones (fixed).
  const std::set<int> fixed{0, 1, 2};
  const PoseGraphStats s = OptimisePoseGraph(&map, edges, {{n - 1, w.truth.back(), 1e4}}, fixed);
  EXPECT_EQ(s.keyframes, n);
  EXPECT_EQ(s.fixed, 3);
  EXPECT_LT(s.final_cost, 0.1 * s.initial_cost);
  EXPECT_LT(CentreError(map.keyframe(n - 1).T_c_w, w.truth.back()), 0.01);
  EXPECT_LT(RotationAngle(map.keyframe(n - 1).T_c_w.linear() * w.truth.back().linear().transpose()), 0.002);
  for (int k : fixed) EXPECT_TRUE(map.keyframe(k).T_c_w.isApprox(w.drifted[static_cast<size_t>(k)], 1e-12));
  // the error is spread along the walk: the middle is better than before, too
  EXPECT_LT(CentreError(map.keyframe(n / 2).T_c_w, w.truth[n / 2]), 0.6 * mid_before);
}

TEST(PoseGraph, EssentialGraphHoldsTheChainAndStrongCovisibilityOnce) {
  Map map;
  for (int k = 0; k < 5; ++k) {
    KeyFrame& kf = map.AddKeyFrame();
    kf.T_c_w.translation() = Eigen::Vector3d(k, 0, 0);
  }
  map.keyframe(2).bad = true;
  // covisibility: 0-4 strong (kept), 0-1 strong (the chain's already), 1-3 weak (dropped)
  map.keyframe(0).covisible = {{4, 150}, {1, 300}};
  map.keyframe(4).covisible = {{0, 150}};
  map.keyframe(1).covisible = {{0, 300}, {3, 40}};
  map.keyframe(3).covisible = {{1, 40}};
  const std::vector<PoseGraphEdge> edges = EssentialGraph(map);
  std::set<std::pair<int, int>> pairs;
  for (const auto& e : edges) {
    pairs.insert({e.from, e.to});
    // measured from the current poses
    EXPECT_TRUE(e.T_from_to.isApprox(map.keyframe(e.from).T_c_w * map.keyframe(e.to).T_c_w.inverse(), 1e-12));
  }
  EXPECT_EQ(pairs, (std::set<std::pair<int, int>>{{0, 1}, {1, 3}, {3, 4}, {0, 4}}));
  EXPECT_EQ(edges.size(), 4u);
}

TEST(PoseGraph, PointsAndMarkersMoveRigidlyWithTheirKeyFrames) {
  Map map;
  KeyFrame& a = map.AddKeyFrame();
  KeyFrame& b = map.AddKeyFrame();
  b.T_c_w.translation() = Eigen::Vector3d(-1, 0, 0);
  MapPoint& p = map.AddPoint(Eigen::Vector3d(1.5, 0.2, 3.0));
  p.first_keyframe = 1;
  p.observations = {{0, 0}, {1, 0}};
  p.normal = Eigen::Vector3d(0, 0, 1);
  MapPoint& q = map.AddPoint(Eigen::Vector3d(0.1, 0.2, 2.0));
  q.first_keyframe = 0;
  q.observations = {{0, 1}};
  MapMarker& m = map.Marker(7, 0.17);
  m.valid = true;
  m.T_w_m.translation() = Eigen::Vector3d(1.0, 0.0, 4.0);
  m.observations = {{1, 0}};
  const std::vector<Pose3> before{a.T_c_w, b.T_c_w};
  const Eigen::Vector3d p_in_b = b.T_c_w * p.position;
  const Pose3 m_in_b = b.T_c_w * m.T_w_m;
  const Eigen::Vector3d q_before = q.position;
  // keyframe 1 corrected by a turn and a shift; keyframe 0 stays
  b.T_c_w = Pose3(Eigen::Translation3d(0.3, -0.1, 0.2)) * Pose3(ExpSO3(Eigen::Vector3d(0.0, 0.2, 0.05))) * b.T_c_w;
  MoveWithKeyFrames(&map, before);
  EXPECT_LT((b.T_c_w * p.position - p_in_b).norm(), 1e-12);
  EXPECT_TRUE((b.T_c_w * m.T_w_m).isApprox(m_in_b, 1e-12));
  EXPECT_LT((q.position - q_before).norm(), 1e-12);
  EXPECT_NEAR(p.normal.norm(), 1.0, 1e-12);
  EXPECT_GT((p.normal - Eigen::Vector3d(0, 0, 1)).norm(), 0.1);  // turned with the keyframe
}

// A map 5 % small (a monocular map's scale drift) with exact views: twelve keyframes
// 20 cm apart along a wall 2 m away, 400 points on it, two 17 cm markers, and one
// keyframe (the seventh) that sees twelve points and no marker. The points cannot tell
// the scale; the markers' corners can. Held fixed where it had drifted (the default),
// the weak keyframe pins the map: the scale stays 0.946, the last keyframe 12 cm off.
// Carried (LocalBaOptions::carry_weak_keyframes), only the first keyframe is held: the
// map comes back to its true size, and the weak keyframe, left out of the adjustment,
// moves with its neighbours.
TEST(GlobalAdjustment, MarkersTakeAShrunkMapToTheirScalePastAWeakKeyFrame) {
  const CameraCalibration calib;
  const PinholeCamera cam(calib);
  const ScalePyramid pyramid(8, 1.2);
  const int n = 12, weak = 6;
  const double shrink = 0.95;
  const Eigen::Vector3d c0(0.0, -1.0, 1.3);  // the first camera's centre: the shrink is about it
  auto shrunk = [&](const Eigen::Vector3d& x) -> Eigen::Vector3d { return c0 + shrink * (x - c0); };
  std::vector<Pose3> truth, marker_truth;
  auto build = [&]() {
    Map map;
    truth.clear();
    marker_truth.clear();
    for (int k = 0; k < n; ++k) {
      Pose3 T_w_c = Pose3::Identity();
      T_w_c.linear() << 1, 0, 0, 0, 0, 1, 0, -1, 0;  // camera z along world +y, image down = -z
      T_w_c.translation() = c0 + Eigen::Vector3d(0.2 * k, 0.0, 0.0);
      truth.push_back(T_w_c.inverse());
      T_w_c.translation() = shrunk(T_w_c.translation());
      KeyFrame& kf = map.AddKeyFrame();
      kf.T_c_w = T_w_c.inverse();
      kf.stamp = 0.25 * k;
    }
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> along(-1.5, 3.7), up(0.2, 2.4), relief(0.0, 0.5);
    int weak_views = 0;
    for (int i = 0; i < 400; ++i) {
      const Eigen::Vector3d X(along(rng), 1.0 - relief(rng), up(rng));
      MapPoint& mp = map.AddPoint(shrunk(X));
      for (int k = 0; k < n; ++k) {
        const Eigen::Vector3d p = truth[static_cast<size_t>(k)] * X;
        const Eigen::Vector2d uv = cam.Project(p);
        if (p.z() < 0.1 || !cam.Inside(uv, 10.0) || (k == weak && (i % 8 != 0 || ++weak_views > 12))) continue;
        AddPointView(&map, k, &mp, uv);
      }
    }
    for (double x : {0.3, 1.9}) {
      Pose3 T_w_m = Pose3::Identity();
      T_w_m.linear() << 1, 0, 0, 0, 0, -1, 0, 1, 0;  // on the wall y = 1, facing -y
      T_w_m.translation() = Eigen::Vector3d(x, 1.0, 1.3);
      marker_truth.push_back(T_w_m);
      MapMarker& m = map.Marker(static_cast<int>(marker_truth.size()), 0.17);
      m.valid = true;
      m.T_w_m = T_w_m;
      m.T_w_m.translation() = shrunk(T_w_m.translation());
      const auto corners = MarkerCorners(0.17);
      for (int k = 0; k < n; ++k) {
        if (k == weak) continue;
        MarkerObservation o;
        o.id = m.id;
        for (size_t c = 0; c < 4; ++c) {
          const Eigen::Vector3d p = truth[static_cast<size_t>(k)] * (T_w_m * corners[c]);
          o.corners_px[c] = o.corners_undistorted[c] = cam.Project(p);
        }
        o.side_px = 0.17 * cam.fx / 2.0;
        map.keyframe(k).features.markers.push_back(o);
        m.observations.push_back({k, static_cast<int>(map.keyframe(k).features.markers.size()) - 1});
      }
    }
    return map;
  };
  Map map = build();
  ASSERT_GE(map.keyframe(weak).point_of.size(), 10u);
  ASSERT_LT(map.keyframe(weak).point_of.size(), 30u);  // under global_min_observations

  auto scale = [&](const Map& m) { return (m.keyframe(n - 1).Centre() - c0).norm() / (0.2 * (n - 1)); };

  // held fixed (the default), the weak keyframe pins the map where it had drifted
  LocalBaOptions o;
  const LocalBaStats held = GlobalBundleAdjustment(&map, cam, pyramid, o);
  EXPECT_EQ(held.fixed_keyframes, 2);
  EXPECT_EQ(held.carried_keyframes, 0);
  RecordProperty("scale_held", std::to_string(scale(map)));
  EXPECT_LT(scale(map), 0.96);
  EXPECT_GT(CentreError(map.keyframe(n - 1).T_c_w, truth.back()), 0.08);

  map = build();
  o.carry_weak_keyframes = true;
  const LocalBaStats stats = GlobalBundleAdjustment(&map, cam, pyramid, o);
  EXPECT_EQ(stats.fixed_keyframes, 1);
  EXPECT_EQ(stats.carried_keyframes, 1);
  EXPECT_EQ(stats.local_keyframes, n - 2);
  RecordProperty("scale_carried", std::to_string(scale(map)));
  EXPECT_NEAR(scale(map), 1.0, 0.002);
  for (int k = 0; k < n; ++k) {
    if (k == weak) continue;
    EXPECT_LT(CentreError(map.keyframe(k).T_c_w, truth[static_cast<size_t>(k)]), 0.005) << k;
  }
  // carried with its neighbours, half-way between their corrections: no longer 6 cm off
  EXPECT_LT(CentreError(map.keyframe(weak).T_c_w, truth[weak]), 0.005);
  for (size_t m = 0; m < marker_truth.size(); ++m) {
    const Pose3& T = map.FindMarker(static_cast<int>(m) + 1)->T_w_m;
    EXPECT_LT((T.translation() - marker_truth[m].translation()).norm(), 0.005) << m;
  }
}


// A marker 2 m off a wall of points, seen by six keyframes that see the points too (exact
// views), then by a seventh, 0.8 m from it, that sees nothing else (a blank stretch
// tracked on the marker alone), at its true pose. The map holds the marker 3 deg and
// 2 cm off its truth. With LocalBaOptions::marker_hold_min_points, the local
// adjustment of that keyframe keeps the marker where it is and places the
// keyframe by it, as tracking on it would; off, the six keyframes' views pull the marker
// back to its truth. A keyframe that holds points is adjusted as ever.
TEST(LocalAdjustment, AKeyFrameWithoutPointsKeepsTheMarkersWhereTheyAre) {
  const CameraCalibration calib;
  const PinholeCamera cam(calib);
  const ScalePyramid pyramid(8, 1.2);
  const int n = 6, blank = n;
  Pose3 marker_truth = Pose3::Identity();
  marker_truth.linear() << 1, 0, 0, 0, 0, -1, 0, 1, 0;  // on the wall y = 1, facing -y
  marker_truth.translation() = Eigen::Vector3d(0.5, 1.0, 1.3);
  Pose3 marker_mapped = marker_truth;
  marker_mapped.linear() = ExpSO3(Eigen::Vector3d(0.0, 0.0, 3.0 * M_PI / 180.0)) * marker_truth.linear();
  marker_mapped.translation() += Eigen::Vector3d(0.02, 0.0, 0.0);
  auto camera = [](const Eigen::Vector3d& c) {
    Pose3 T_w_c = Pose3::Identity();
    T_w_c.linear() << 1, 0, 0, 0, 0, 1, 0, -1, 0;  // camera z along world +y
    T_w_c.translation() = c;
    return T_w_c.inverse();
  };
  std::vector<Pose3> truth;
  for (int k = 0; k < n; ++k) truth.push_back(camera(Eigen::Vector3d(0.2 * k, -1.0, 1.3)));
  truth.push_back(camera(Eigen::Vector3d(0.5, 0.2, 1.3)));
  const auto corners = MarkerCorners(0.17);
  auto view = [&](int id, const Pose3& T_c_w) {
    MarkerObservation o;
    o.id = id;
    for (size_t c = 0; c < 4; ++c) o.corners_px[c] = o.corners_undistorted[c] = cam.Project(T_c_w * (marker_truth * corners[c]));
    o.side_px = 0.17 * cam.fx / (T_c_w * marker_truth.translation()).z();
    return o;
  };
  auto build = [&](int blank_points) {
    Map map;
    for (int k = 0; k <= n; ++k) {
      KeyFrame& kf = map.AddKeyFrame();
      kf.T_c_w = truth[static_cast<size_t>(k)];
      kf.stamp = 0.25 * k;
    }
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> along(-1.0, 2.0), up(0.3, 2.3), relief(0.0, 0.4);
    for (int i = 0; i < 600; ++i) {
      const Eigen::Vector3d X(along(rng), 1.0 - relief(rng), up(rng));
      MapPoint& mp = map.AddPoint(X);
      for (int k = 0; k <= n; ++k) {
        if (k == blank && i >= blank_points) continue;
        const Eigen::Vector3d p = truth[static_cast<size_t>(k)] * X;
        const Eigen::Vector2d uv = cam.Project(p);
        if (p.z() < 0.1 || !cam.Inside(uv, 10.0)) continue;
        AddPointView(&map, k, &mp, uv);
      }
    }
    MapMarker& m = map.Marker(1, 0.17);
    m.valid = true;
    m.T_w_m = marker_mapped;
    for (int k = 0; k <= n; ++k) {
      map.keyframe(k).features.markers.push_back(view(1, truth[static_cast<size_t>(k)]));
      m.observations.push_back({k, 0});
    }
    for (int k = 0; k <= n; ++k) map.UpdateCovisibility(k);
    return map;
  };
  const auto marker_error_deg = [&](const Pose3& T) {
    return RotationAngle(T.linear().transpose() * marker_truth.linear()) * 180.0 / M_PI;
  };
  LocalBaOptions o;
  o.marker_hold_min_points = 20;
  {
    Map map = build(0);
    ASSERT_TRUE(map.keyframe(blank).point_of.empty());
    const LocalBaStats stats = LocalBundleAdjustment(&map, blank, cam, pyramid, o);
    EXPECT_TRUE(stats.markers_held);
    EXPECT_FALSE(stats.rejected);
    EXPECT_LT((map.FindMarker(1)->T_w_m.matrix() - marker_mapped.matrix()).cwiseAbs().maxCoeff(), 1e-12);
    // the blank keyframe sees the marker as it truly does, from where the map has it
    const Pose3 T_c_m = map.keyframe(blank).T_c_w * marker_mapped;
    const Pose3 T_c_m_true = truth[blank] * marker_truth;
    EXPECT_LT((T_c_m.translation() - T_c_m_true.translation()).norm(), 1e-3);
    EXPECT_LT(RotationAngle(T_c_m.linear().transpose() * T_c_m_true.linear()), 0.1 * M_PI / 180.0);
  }
  {
    Map map = build(0);
    o.marker_hold_min_points = 0;
    const LocalBaStats stats = LocalBundleAdjustment(&map, blank, cam, pyramid, o);
    EXPECT_FALSE(stats.markers_held);
    RecordProperty("marker_error_refitted_deg", std::to_string(marker_error_deg(map.FindMarker(1)->T_w_m)));
    EXPECT_LT(marker_error_deg(map.FindMarker(1)->T_w_m), 1.0);  // the six keyframes' views: back towards the truth
  }
  {
    Map map = build(600);  // the seventh keyframe sees points as well: adjusted as ever
    ASSERT_GE(map.keyframe(blank).point_of.size(), 20u);
    o.marker_hold_min_points = 20;
    const LocalBaStats stats = LocalBundleAdjustment(&map, blank, cam, pyramid, o);
    EXPECT_FALSE(stats.markers_held);
    EXPECT_LT(marker_error_deg(map.FindMarker(1)->T_w_m), 1.0);
  }
}

}  // namespace
}  // namespace mhslam::slam
