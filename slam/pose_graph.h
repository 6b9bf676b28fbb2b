// Pose-graph optimisation over the keyframes, the first step of a loop correction
// (ORB-SLAM's essential-graph optimisation, in SE(3): the markers fix the scale of a
// marker SLAM, so a Sim(3) graph would only add a gauge freedom).
//
// Nodes are keyframe poses T_c_w. An edge (i, j) holds the relative pose
// T_ci_cj = T_ci_w * T_cj_w^-1 as it was measured before the correction; a prior pins
// one keyframe to an absolute pose (the loop: the pose a re-observed marker implies).
// Residual of an edge: E = T_meas^-1 * T_i * T_j^-1, r = sqrt(w) * (t_E [m], 2 vec(q_E)
// [rad]); one metre and one radian weigh the same (as ORB-SLAM's identity information).
#pragma once

#include <set>
#include <vector>

#include "core/pose.h"
#include "slam/map.h"

namespace mhslam::slam {

struct PoseGraphEdge {
  int from = -1, to = -1;
  Pose3 T_from_to = Pose3::Identity();  // T_c_from_w * T_c_to_w^-1
  double weight = 1.0;
};

struct PoseGraphPrior {
  int keyframe = -1;
  Pose3 T_c_w = Pose3::Identity();
  double weight = 1e4;
};

struct PoseGraphOptions {
  int min_covisibility = 100;  // covisible pairs sharing at least this much join the graph
  int iterations = 20;
  double segment_weight = 1e-3;  // the chain edge into a KeyFrame::segment_start or weak_link
};

struct PoseGraphStats {
  int keyframes = 0, fixed = 0, edges = 0;
  double initial_cost = 0.0, final_cost = 0.0;
  double seconds = 0.0;
};

// The essential graph of the map as it is now: each keyframe to the previous good one
// (the spanning chain in time order; into a segment start or a weak link with weight
// options.segment_weight) and every covisible pair with at least
// options.min_covisibility weight, each pair once, from the current poses.
std::vector<PoseGraphEdge> EssentialGraph(const Map& map, const PoseGraphOptions& options = {});

// Optimises the poses of the keyframes the edges and priors touch, except `fixed`.
PoseGraphStats OptimisePoseGraph(Map* map, const std::vector<PoseGraphEdge>& edges,
                                 const std::vector<PoseGraphPrior>& priors, const std::set<int>& fixed,
                                 const PoseGraphOptions& options = {});

// After the keyframes moved from `before` (T_c_w per keyframe id) to their current
// poses: every map point and marker moves rigidly with its reference keyframe (a
// point's first keyframe, a marker's first observation), X' = T_c_w'^-1 T_c_w X.
void MoveWithKeyFrames(Map* map, const std::vector<Pose3>& before);

}  // namespace mhslam::slam
