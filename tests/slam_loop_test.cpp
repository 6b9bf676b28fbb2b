// Loop correction pieces on known truth: a drifted chain of keyframes pulled back by
// a loop prior through the pose graph, the essential graph's edges, and points and
// markers carried rigidly with their keyframes.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "slam/map.h"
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

}  // namespace
}  // namespace mhslam::slam
