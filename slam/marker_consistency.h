// Whether the markers a frame sees agree with a camera pose in the map: the check that
// keeps a relocalisation in a look-alike place (identical rooms, repeated posters) out of
// the trajectory. Marker ids are unique in a building, so one kind of evidence is
// decisive:
//  - a marker detected where the map holds a different one (their centres closer than
//    two markers can be without overlapping, allowing for the drift of the map at that
//    depth, and facing the same way);
// and one is suggestive:
//  - a mapped marker the pose puts squarely in view (inside the image, large, facing
//    the camera) that the frame does not detect. An occluder may hide it, and a pose a
//    few decimetres and degrees off (a right but rough relocalisation) puts one in view
//    that is not, so System acts on the first kind only.
#pragma once

#include <vector>

#include "core/pose.h"
#include "slam/frame.h"
#include "slam/map.h"
#include "slam/marker_detector.h"

namespace mhslam::slam {

struct MarkerConsistencyOptions {
  // A detection is the same place as a mapped marker of another id when their centres
  // are within overlap_sides * size + depth_fraction * depth (metres) and their normals
  // within 45 deg.
  double overlap_sides = 0.8;
  double depth_fraction = 0.05;
  // A mapped marker counts as "squarely in view" when all its corners project at least
  // margin_px inside the image, its mean side is at least min_side_px and the camera sees
  // its face at no more than acos(min_facing) off its normal.
  double margin_px = 10.0;
  double min_side_px = 40.0;
  double min_facing = 0.6;
};

struct MarkerConsistency {
  // Detections standing where a mapped marker of another id stands: (detected, mapped).
  std::vector<std::pair<int, int>> foreign;
  // Mapped markers squarely in view that are not detected.
  std::vector<int> missing;
  bool Contradicts() const { return !foreign.empty() || !missing.empty(); }
};

// `detected` are the frame's markers (their undistorted corners and IPPE poses); the
// map's valid markers are compared under the pose T_c_w.
MarkerConsistency CheckMarkers(const Map& map, const PinholeCamera& cam, const std::vector<MarkerObservation>& detected,
                               const Pose3& T_c_w, const MarkerConsistencyOptions& options = {});

// How far a view of a mapped marker is turned against the map under pose T_c_w: the
// smaller rotation angle (radians) between either IPPE solution and the marker's mapped
// orientation seen from T_c_w (T_c_w * T_w_m). A few degrees are the view's noise and
// drift tracking takes up; tens of degrees say the map has turned since it mapped the
// marker (SlamOptions::keyframe_marker_max_turn_deg).
double MarkerTurnAgainstMap(const MarkerObservation& view, const Pose3& T_c_w, const Pose3& T_w_m);

}  // namespace mhslam::slam
