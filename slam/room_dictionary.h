// The room dictionary fed to the SLAM (rooms.yaml of a sequence): the marker
// dictionary, the marker size and, per room, its kind and marker ids only (no poses),
// as the paper's system takes it.
//
//   dictionary: DICT_APRILTAG_36h11
//   marker_size: 0.17            # metres
//   rooms:
//     - {id: 1, name: corridor, kind: corridor, markers: [1, 2, 3]}   # corridor | room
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
};

// Parses rooms.yaml text; `name` in messages (file, line, key).
RoomDictionary ParseRoomDictionary(const std::string& text, const std::string& name);
RoomDictionary ReadRoomDictionary(const std::string& path);

}  // namespace mhslam::slam
