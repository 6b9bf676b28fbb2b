// Rooms of the semantic layer from the room dictionary (paper III-B, "Rooms"): the
// dictionary names each room's marker ids and its kind, nothing about poses. Once the
// walls holding a room's markers are mapped (slam/walls.h), they are sorted into sides
// by their normals: the room's largest wall and the walls facing the same way (within
// max_side_angle_deg) are side 0, those facing it are side 1; for a four-wall room the
// walls perpendicular to side 0 (within the same angle) give sides 2 and 3 the same way.
//
//  - corridor (kind corridor): a two-wall room once sides 0 and 1 both hold a wall;
//  - room (kind room): a four-wall room once all four sides hold one, a two-wall room
//    from whichever opposite pair is complete until then.
//
// The room node is its centre (core/room_geometry.h, paper eqs. 3 and 5; c the mean of
// the room's marker centres), set when the room forms or its sides change and refined
// by the bundle adjustment through the wall-to-room factors (paper eqs. 4 and 6, one per
// combination of one wall from each side). mhslam adds what the paper's room kinds
// state but its factors leave free: opposite walls are parallel and, in a four-wall
// room, the two pairs are perpendicular (RoomOptions::structure).
#pragma once

#include "slam/map.h"
#include "slam/room_dictionary.h"

namespace mhslam::slam {

struct RoomOptions {
  bool enabled = true;               // --no-rooms: walls only
  double max_side_angle_deg = 20.0;  // a wall's normal vs its side's direction
  double sigma_centre_m = 0.02;      // wall-to-room factor, per axis
  double centre_chi2 = 7.815;        // its Huber threshold (3 DoF)
  bool structure = true;             // parallel opposite walls, perpendicular pairs
  // Parallelism's sigma: of the order of the walls' own normal errors (the markers', a
  // few degrees), so that a wall mapped off its markers' plane is not held against
  // them; at 1 deg a wall mapped 10 deg off pulled the map with it (seq01's ci cut:
  // semantic +62 % against the baseline, at 3 deg -39 %).
  double sigma_structure_deg = 3.0;
  void Check() const;  // throws InputError
};

// Forms, updates and removes the map's rooms from its walls; returns how many rooms
// formed or changed sides.
int UpdateRooms(Map* map, const RoomDictionary& rooms, const RoomOptions& options);

// The centre the room's walls give (the first wall of each side) for its anchor; false
// when a wall of a needed side is missing.
bool RoomCentreFromWalls(const Map& map, const MapRoom& room, Eigen::Vector3d* centre);

// The anchor c of core/room_geometry.h: the mean centre of the room's walls' markers;
// false when none is mapped.
bool RoomAnchor(const Map& map, const MapRoom& room, Eigen::Vector3d* anchor);

// Every room's anchor and centre recomputed from its walls as they are now (after the
// map was moved, by a loop correction).
void RefitRooms(Map* map);

}  // namespace mhslam::slam
