// Tracked matches checked against a rendered scene's truth. `mhslam run
// --record-matches` writes each tracked frame's keypoint matches to map points
// (matches.txt). Here the keypoint of the map point's first keyframe is cast into the
// scene from that keyframe's true pose, and the surface point it hits is projected into
// the frame by the frame's true pose: the match is right when the frame's keypoint lies
// within right_px pixels at its pyramid level (right_px x octave_scale^octave) of it.
// For the right ones the map point's depth in the frame, as tracked, is compared with
// that point's true depth. So a run shows where tracking held on to wrong matches (a
// repetitive texture, a wall's points matched into the room seen through its door) and
// where the map's scale went (points triangulated from poses that had slid).
//
// A keypoint's truth pose is the trajectory's at its row's instant (a rolling shutter:
// t + (v - (H - 1) / 2) * line_s, the undistorted row v standing for the read-out one),
// interpolated between the truth's stamps. Only depths and pixels are compared, so the
// run's world frame need not be aligned with the truth's.
#pragma once

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/calibration.h"
#include "core/trajectory.h"

namespace mhslam::eval {

// Distance (metres) to the first surface along a ray in the truth's world frame, or none.
using SurfaceCast = std::function<std::optional<double>(const Eigen::Vector3d& origin_w, const Eigen::Vector3d& direction_w)>;

// A name for the surface a true point lies on ("ceiling", "wall brick", ...), or "".
using SurfaceLabel = std::function<std::string(const Eigen::Vector3d& p_w)>;

struct MatchTruthOptions {
  // A match is right within right_px x octave_scale^octave pixels (ORB-SLAM's inlier
  // bound is 2.45 sigma, sigma = octave_scale^octave; a keypoint itself wanders about a
  // pixel at its level along a track, which the truth does not).
  double right_px = 4.0;
  double octave_scale = 1.2;
};

struct FrameMatchTruth {
  double stamp = 0.0;
  int matches = 0;
  int cast = 0;   // matches whose first view's ray hits a surface in front of the frame's camera
  int right = 0;  // ... and projects near the frame's keypoint
  // Medians over the frame's right matches (NaN without any): the map point's depth in
  // the frame as tracked, the true depth, and their ratio (1: the map has the true scale there).
  double depth_est = 0.0, depth_true = 0.0, depth_ratio = 0.0;
  double RightShare() const { return cast ? static_cast<double>(right) / cast : 0.0; }
};

// The points a keyframe was the first to see, when tracking first matched them right:
// how far off in depth the keyframe made them (a keyframe on a slid pose makes its points
// at the wrong depth, and tracking carries on at that scale).
// With it, the keyframe's step from the keyframe before it in this list (its pose as
// tracking had it at that first match, against the truth at the two stamps): a step too
// short for the turn, or turned aside, is what makes the points' depths wrong.
struct KeyFrameBirth {
  double stamp = 0.0;
  int points = 0;
  double depth_ratio = 0.0;  // median over its points of the depth ratio at that first match
  double step_est_m = 0.0, step_true_m = 0.0;  // camera centre's step (0 for the first)
  double step_direction_deg = 0.0;  // angle between the two steps in the earlier camera's frame
};

struct SurfaceTally {
  long cast = 0, right = 0;
};

struct MatchTruth {
  std::vector<FrameMatchTruth> frames;
  std::vector<KeyFrameBirth> keyframes;  // by stamp
  // By the surface the map point's first view truly sees (with a SurfaceLabel): which
  // textures give the wrong matches.
  std::map<std::string, SurfaceTally> surfaces;
  long matches = 0, cast = 0, right = 0;
  // Over all right matches: the depth ratio's median and 10th / 90th percentiles.
  double depth_ratio_median = 0.0, depth_ratio_p10 = 0.0, depth_ratio_p90 = 0.0;
  double RightShare() const { return cast ? static_cast<double>(right) / static_cast<double>(cast) : 0.0; }
};

// Reads matches.txt at `path` (InputError naming the file and line on a malformed one;
// frames outside the truth's time span are an error too).
MatchTruth CheckMatches(const std::string& path, const Trajectory& truth, const CameraCalibration& calibration,
                        const SurfaceCast& cast, const MatchTruthOptions& options = {},
                        const SurfaceLabel& label = nullptr);

// One line a frame: stamp, matches, cast, right, right share, the three depth medians.
std::string MatchTruthCsv(const MatchTruth& truth);
// One line a keyframe: stamp, points, depth ratio.
std::string KeyFrameBirthCsv(const MatchTruth& truth);

}  // namespace mhslam::eval
