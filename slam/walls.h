// Walls of the semantic layer from the mapped markers (paper III-B, "Walls"): every
// mapped marker gives a plane (its z axis and centre in the world). A marker joins the
// wall of its room (from the room dictionary; without one, any wall) whose plane it
// agrees with: normals within max_angle_deg and its centre within max_offset_m of the
// plane (room_max_offset_m in a room of the dictionary; outside its rooms, also within
// max_gap_m of one of the wall's markers);
// otherwise it starts a new wall. A wall's plane starts as the fit to its markers
// (mean normal, mean offset) and is then refined by the bundle adjustment through the
// marker-to-wall factors. A marker that no longer agrees with its wall after the
// markers were refined (twice the thresholds) leaves it and is placed again, and two
// walls that now agree (the markers of each would join the other) become one. Only
// markers seen well enough join walls (WallOptions::min_side_px).
#pragma once

#include <optional>
#include <vector>

#include "slam/map.h"
#include "slam/room_dictionary.h"

namespace mhslam::slam {

struct WallOptions {
  double max_angle_deg = 10.0;   // a marker's normal vs the wall's
  double max_offset_m = 0.10;    // a marker's centre vs the wall's plane
  double max_gap_m = 4.0;        // outside the dictionary's rooms: nearest marker of the wall
  // A room of the dictionary has one wall a side (a corridor two, a room four), so a
  // marker of the room joins the wall it faces the way of up to this far from its plane
  // (markers in none of its rooms: max_offset_m and max_gap_m): the map drifts along a
  // wall (marker_wall_small: one 7 m wall of 8 markers mapped as three, 3 and 21 cm
  // apart), and the marker-to-wall factors then pull the markers back into one plane.
  double room_max_offset_m = 0.5;
  // The marker-to-wall factor's standard deviations: the marker's normal vs the wall's
  // (radians of the tangent components) and its centre's distance to the plane.
  double sigma_angle_deg = 1.0;
  double sigma_offset_m = 0.01;
  // Observation quality (Map::MarkerBestSidePx): a marker never seen larger than
  // min_side_px forms or joins no wall yet (its orientation is a guess from far away);
  // one never seen as large as full_weight_side_px has its sigmas scaled up by
  // full_weight_side_px / side.
  double min_side_px = 25.0;
  double full_weight_side_px = 60.0;
  // Point-on-wall factors (off: an ablation, --point-plane): the map points within
  // point_max_distance_m of a wall's plane and point_max_reach_m of one of its markers
  // (AssignPointsToWalls, decided again at each adjustment) are tied to its plane,
  // sigma point_sigma_m, Huber-robust.
  bool point_on_wall = false;
  double point_sigma_m = 0.02;
  double point_max_distance_m = 0.05;
  double point_max_reach_m = 2.0;
  void Check() const;  // throws InputError
};

// Assigns the valid markers that have no wall yet (re-places those that drifted off
// theirs, merges walls that agree). Returns the number of walls whose membership changed.
int UpdateWalls(Map* map, const std::optional<RoomDictionary>& rooms, const WallOptions& options);

// Map points on the walls (paper III-B): a good point within max_distance_m of a
// wall's plane and within max_reach_m (along the plane) of one of its markers belongs
// to it (the nearest plane when several qualify). Returns each point's wall id, -1 for
// none, indexed by point id.
std::vector<int> AssignPointsToWalls(const Map& map, double max_distance_m = 0.05, double max_reach_m = 2.0);
// The same rule for one position, over the walls listed in `candidates` (all walls
// when null): the id of the wall it belongs to, or -1.
int WallOfPoint(const Map& map, const Eigen::Vector3d& position, double max_distance_m, double max_reach_m,
                const std::vector<int>* candidates = nullptr);

// The marker-to-wall factor's sigma scale for a marker seen at best this large (>= 1).
double WallSigmaScale(double full_weight_side_px, double best_side_px);

// Least-squares plane of a wall's markers (mean normal, mean offset); false when none
// of its markers is valid.
bool FitWall(const Map& map, MapWall* wall);

}  // namespace mhslam::slam
