// The room dictionary fed to the SLAM (rooms.yaml of a sequence): the marker
// dictionary, the marker size and, per room, its kind and marker ids only (no poses),
// as the paper's system takes it.
//
//   dictionary: DICT_APRILTAG_36h11
//   marker_size: 0.17            # metres
//   rooms:
//     - {id: 1, name: corridor, kind: corridor, markers: [1, 2, 3]}   # corridor | room
//
// or the JSON form the paper's successor (vS-Graphs) keeps for real buildings:
//   {"rooms": [{"name": "ARG Corr.", "markers": [[15, 17], [12, 13]], "doorMarkers": [0, 5]}],
//    "doors": [{"name": "Office-421 Door", "marker": 0}]}
// read as: rooms numbered 1.. in order, their markers the union of the groups, kind
// corridor when the name says so ("corr", "hall"), else room; door markers (on door
// leaves, not on walls) kept apart: the wall layer does not use them. Dictionary and
// marker size are not in that form: the defaults, or the flags.
#pragma once

#include <string>
#include <vector>

namespace mhslam::slam {

enum class RoomKind { kCorridor, kRoom };

struct RoomEntry {
  int id = 0;
  std::string name;
  RoomKind kind = RoomKind::kCorridor;
  std::vector<int> markers;
};

struct RoomDictionary {
  std::string dictionary = "DICT_APRILTAG_36h11";
  double marker_size = 0.17;  // metres
  std::vector<RoomEntry> rooms;
  std::vector<int> door_markers;  // markers on doors: no walls from them
  bool IsDoorMarker(int id) const;
};

// Parses rooms.yaml text (or the JSON form, by its first character); `name` in
// messages (file, line, key).
RoomDictionary ParseRoomDictionary(const std::string& text, const std::string& name);
RoomDictionary ReadRoomDictionary(const std::string& path);

}  // namespace mhslam::slam
