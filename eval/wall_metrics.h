// Wall-plane errors of an estimated map against reference walls (the LiDAR reference's
// extracted planes, or the exact truth of gt_map.yaml), once the estimate has been
// brought into the reference frame (by the ATE alignment).
//
// Matching: a pair qualifies when the normals agree within `max_angle_deg` (unsigned)
// and the estimated plane passes within `max_offset_m` of the reference wall's centre;
// pairs are taken greedily by angle-normalised cost, one-to-one. Per matched wall:
//   angle_deg  — angle between the planes' normals (unsigned);
//   offset_m   — distance of the reference wall's centre to the estimated plane;
//   rms_m      — RMS distance of the reference wall's sample points to the estimated
//                plane (independent of the origin, unlike a difference of d).
// Precision = matched / estimated walls, recall = matched / reference walls.
//
// Against the exact truth (gt_map.yaml), walls are associated by identity instead
// (AssociateWallsByMarkers): the truth lists the markers on each wall, the map the
// markers that joined each of its walls, so an estimated wall belongs to the true wall
// that holds its markers, whatever its error (a drifted map's walls are compared, not
// dropped by a threshold). Per true wall the estimated wall holding most of its markers
// is its counterpart; another estimated wall on the same true wall is a split (one true
// wall mapped twice), one holding markers of several true walls is mixed, one holding
// none of the labelled markers is unlabelled: none of these is matched, so precision
// counts them against the map. Only labelled walls (with markers) are references, and
// recall counts the walls the run could have found (holding a marker it mapped);
// recall_labelled counts all of them.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace mhslam::eval {

struct WallPlane {
  std::string id;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();  // unit, n.x + d = 0
  double d = 0.0;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();   // a point on the wall, its middle
  std::vector<Eigen::Vector3d> samples;               // points on the wall (reference only)
  std::vector<int> markers;                           // marker ids on it (truth; the map's: those that joined it)
};

struct WallMatchOptions {
  double max_angle_deg = 10.0;
  double max_offset_m = 0.3;
  void Check() const;  // throws InputError
};

struct WallError {
  std::string reference_id, estimate_id;
  double angle_deg = 0.0, offset_m = 0.0, rms_m = 0.0;
};

struct WallMetrics {
  std::vector<WallError> matched;
  size_t reference_walls = 0, estimated_walls = 0;
  std::optional<double> precision, recall;  // absent when there is nothing to divide by
  // AssociateWallsByMarkers only: the labelled walls holding a marker the map has, the
  // estimated walls that are splits, mixed or unlabelled, and matched / reference_walls.
  bool by_markers = false;
  size_t reached_walls = 0, split_walls = 0, mixed_walls = 0, unlabelled_walls = 0;
  std::optional<double> recall_labelled;
  std::optional<double> median_angle_deg, max_angle_deg, median_offset_m, max_offset_m, median_rms_m, max_rms_m;
};

WallMetrics MatchWalls(const std::vector<WallPlane>& reference, const std::vector<WallPlane>& estimate,
                       const WallMatchOptions& options = {});

// `truth`: the true walls with their markers (unlabelled ones are skipped); `mapped`:
// the ids of the markers the map has (for reached_walls and recall).
WallMetrics AssociateWallsByMarkers(const std::vector<WallPlane>& truth, const std::vector<WallPlane>& estimate,
                                    const std::vector<int>& mapped);

}  // namespace mhslam::eval
