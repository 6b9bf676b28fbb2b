// The optimisers: a dedicated Gauss-Newton pose refinement for tracking (points and
// marker corners, Huber, ORB-SLAM's four-round outlier classification), and the
// Ceres local bundle adjustment over keyframes, map points and markers.
#pragma once

#include <optional>
#include <vector>

#include "slam/frame.h"
#include "slam/map.h"

namespace mhslam::slam {

struct PoseObservation {
  Eigen::Vector3d X_w;    // world point (a map point or a marker corner)
  Eigen::Vector2d uv;     // undistorted pixel observation
  double inv_sigma2 = 1;  // 1 / pixel variance (the outlier test uses this)
  double weight = 1;      // extra weight in the cost (marker corners)
  bool outlier = false;   // output (and input: excluded from the first round when set)
};

struct PoseOptimizationOptions {
  double chi2 = 5.991;   // 95 % of chi-square, 2 DoF
  int rounds = 4;
  int iterations = 10;   // per round
  // A prior on the camera centre (world, metres) with this sigma, if set: holds the
  // translation where the points leave it free (points at one depth trade a sideways
  // step for a turn).
  std::optional<Eigen::Vector3d> centre_prior;
  double centre_prior_sigma_m = 0.01;
  // A floor under the pose's information, filled in from a prior pose: in each direction
  // where the Hessian of the reprojection errors (translation scaled by floor_depth_m, so
  // that both parts are angles) has an eigenvalue below information_floor (1/rad^2), the
  // prior adds the lack, in that direction only. Points crowded into a sliver of the
  // image tell a turn from a sideways step by little; the prior (the motion model's
  // prediction) then holds that direction and leaves the others to the points.
  std::optional<Pose3> floor_prior;
  double information_floor = 0.0;
  double floor_depth_m = 1.0;
};

// Refines T_c_w; returns the number of inliers. When fewer than three observations stay
// in front of the camera during the solve, it fails: T_c_w is left as it came and every
// observation is marked an outlier.
int OptimizePose(const PinholeCamera& camera, std::vector<PoseObservation>* observations, Pose3* T_c_w,
                 const PoseOptimizationOptions& options = {});

struct LocalBaOptions {
  int max_local_keyframes = 12;  // the new keyframe and its best covisible neighbours
  int max_fixed_keyframes = 20;  // of those seeing the local points from outside
  int iterations = 6;            // before and again after removing outliers
  int global_iterations = 15;    // GlobalBundleAdjustment's, likewise
  int global_min_observations = 30;  // ... which holds keyframes with fewer (a marker counts 4)
  // ... or leaves them out and carries them along: each takes the correction of the
  // adjusted keyframes before and after it, interpolated by its stamp. Held fixed where
  // the map had drifted, they pin its scale there (seq01 seed 1 with unbiased marker
  // corners: 65 of 465 keyframes held the final map 5 % small, SE(3) ATE 0.63 m; carried,
  // 0.20 m). Experimental, off by default: with cornerSubPix's corners (2 % small, see
  // MarkerDetectorOptions::edge_refinement) the freed map takes their scale, and over
  // three seeds at full length two semantic runs lost their way back (seq02 seed 2,
  // seq06 seed 1; README).
  bool carry_weak_keyframes = false;
  // A local adjustment whose new keyframe holds fewer than this many map points (a
  // blank wall tracked on its markers alone) keeps the markers where they are, and the
  // keyframes are placed by them, as tracking on them placed the frames. Experimental,
  // off by default (0). With the side fits and carried keyframes it keeps seq02's walk
  // back past its dead end (full length, three seeds, baseline: 4.29 -> 0.61 m mean;
  // seed 1's heading at 126 s 14 deg off the truth without it, 1.4 deg with); with
  // cornerSubPix's corners it changes little and crosses two ci wall gates
  // (marker_wall_small semantic: 3.2 deg, 11 cm). README.
  int marker_hold_min_points = 0;
  double marker_sigma_px = 1.0;  // marker corner measurement sigma
  // UcoSLAM's markersOptWeight / minMarkersForMaxWeight: visible markers carry up to
  // this fraction of the total weight of a view (all of it with this many markers),
  // so a few marker corners are not drowned by hundreds of weak keypoint matches.
  double marker_weight_fraction = 0.5;
  int markers_for_full_weight = 5;
  double chi2 = 5.991;           // point outlier threshold (2 DoF)
  double marker_chi2 = 15.51;    // marker outlier threshold (8 DoF)
  // Markers not mapped yet (their views ambiguous, or too few) still measure where their
  // centre is: IPPE's two solutions put it at nearly the same point of the camera frame,
  // at the distance the marker's size gives. Such a marker seen from two keyframes of
  // the adjustment joins it as a point, its centre, tied to each view by that position
  // (ba_costs.h MarkerCentreCost): a metric cue where the keyframes' own baseline has
  // shrunk (a turn through a door). The range's sigma is twice the corner sigma over the
  // side in pixels, relative, plus half the two solutions' disagreement; views smaller
  // than marker_centre_min_side_px are not used. Experimental, off by default: over three
  // seeds of the ci forms it lowered the baseline's error (-6.4 % summed on the common
  // frames, 16 of 27 runs) and tracked more (seq03 19-39 -> 62-64 %), but the frames it
  // keeps tracking can be the worse ones: corridor_small at 15 frames/s in colour went
  // 0.12 -> 1.26 m (its east end's turn tracked on with the scale collapsed, where
  // without it the track is lost and resumes).
  bool marker_centres = false;
  double marker_centre_sigma_px = 0.5;
  double marker_centre_min_side_px = 20.0;
  double marker_centre_chi2 = 7.815;  // Huber threshold (3 DoF)
  // Semantic layer: the walls of the local markers join the adjustment, each tied to
  // all its markers by marker-to-wall factors (markers outside the window held fixed).
  bool walls = false;
  double wall_sigma_angle_deg = 1.0;
  double wall_sigma_offset_m = 0.01;
  double wall_full_weight_side_px = 60.0;  // sigmas scaled by WallSigmaScale (slam/walls.h)
  double wall_chi2 = 7.815;      // Huber threshold of a marker-to-wall factor (3 DoF)
  // Also tie the wall to its markers outside the window, held fixed. Off by default:
  // with the older keyframes fixed, a drifted map cannot give way, and a far marker's
  // factor bends the window instead (corridor_small: ATE 0.10 -> 1.5 m); long-range
  // wall constraints belong to a global optimisation.
  bool wall_outer_anchors = false;
  // Point-on-wall factors for the adjustment's points on its walls (WallOptions).
  bool point_on_wall = false;
  double point_wall_sigma_m = 0.02;
  double point_wall_max_distance_m = 0.05;
  double point_wall_reach_m = 2.0;
  double point_wall_chi2 = 3.841;  // Huber threshold (1 DoF)
  // Rooms (slam/rooms.h) all of whose walls are among the adjustment's join it: the
  // room node and its wall-to-room factors, and (room_structure) the parallel and
  // perpendicular wall factors.
  bool rooms = false;
  double room_sigma_centre_m = 0.02;
  double room_centre_chi2 = 7.815;
  bool room_structure = true;
  double room_sigma_structure_deg = 1.0;
  double room_structure_chi2 = 7.815;
};

// Inverse variance of one marker corner in a view with `markers` markers whose point
// observations sum to `point_weight` (sum of inverse variances): never less than the
// corner's measurement weight.
double MarkerCornerWeight(const LocalBaOptions& options, double point_weight, int markers);

struct LocalBaStats {
  int local_keyframes = 0, fixed_keyframes = 0, points = 0, markers = 0;
  int carried_keyframes = 0;  // global: left out, moved with the adjusted keyframes around them
  int observations = 0, outliers_removed = 0;  // residual blocks of every kind; point ones removed
  int point_factors = 0, marker_factors = 0;   // reprojections
  int marker_centre_factors = 0;               // centres of markers not mapped yet
  int walls = 0, wall_factors = 0, point_wall_factors = 0;
  int rooms = 0, room_factors = 0, structure_factors = 0;
  bool rejected = false;  // the solution threw a keyframe far off: not applied
  bool markers_held = false;  // LocalBaOptions::marker_hold_min_points
  double seconds = 0.0;
};

LocalBaStats LocalBundleAdjustment(Map* map, int keyframe, const PinholeCamera& camera, const ScalePyramid& pyramid,
                                   const LocalBaOptions& options = {});

// The whole map at once (the final optimisation): every keyframe but the first, every
// point and marker, and in the semantic layer every wall and room, with the same
// factors as the local adjustment (sparse Schur complement).
LocalBaStats GlobalBundleAdjustment(Map* map, const PinholeCamera& camera, const ScalePyramid& pyramid,
                                    const LocalBaOptions& options = {});

}  // namespace mhslam::slam
