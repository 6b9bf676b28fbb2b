#include "slam/rooms.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/room_geometry.h"

namespace mhslam::slam {
namespace {

// The walls of `candidates` facing `n` (within the angle) and facing away from it,
// each sorted by marker count (largest first), then id.
void SplitSides(const std::vector<const MapWall*>& candidates, const Eigen::Vector3d& n, double cos_max,
                std::vector<int>* along, std::vector<int>* against) {
  for (const MapWall* w : candidates) {
    const double c = w->normal.dot(n);
    if (c >= cos_max) along->push_back(w->id);
    if (c <= -cos_max) against->push_back(w->id);
  }
}

const MapWall* Largest(const std::vector<const MapWall*>& walls) {
  const MapWall* best = nullptr;
  for (const MapWall* w : walls) {
    if (!best || w->markers.size() > best->markers.size()) best = w;
  }
  return best;
}

}  // namespace

void RoomOptions::Check() const {
  if (!(max_side_angle_deg > 0.0 && max_side_angle_deg < 45.0)) throw InputError("room max_side_angle_deg must be in (0, 45)");
  if (!(sigma_centre_m > 0.0) || !(sigma_structure_deg > 0.0) || !(centre_chi2 > 0.0)) {
    throw InputError("room sigmas and centre_chi2 must be > 0");
  }
}

bool RoomCentreFromWalls(const Map& map, const MapRoom& room, Eigen::Vector3d* centre) {
  const int needed = room.shape == RoomShape::kFourWall ? 4 : 2;
  for (int s = 0; s < needed; ++s) {
    if (room.sides[static_cast<size_t>(s)].empty()) return false;
  }
  auto wall = [&](int s) -> const MapWall& { return map.walls()[static_cast<size_t>(room.sides[static_cast<size_t>(s)][0])]; };
  if (room.shape == RoomShape::kTwoWall) {
    *centre = TwoWallRoomCentre(wall(0).normal, wall(0).d, wall(1).normal, wall(1).d, room.anchor);
  } else {
    *centre = FourWallRoomCentre(wall(0).normal, wall(0).d, wall(1).normal, wall(1).d, wall(2).normal, wall(2).d,
                                 wall(3).normal, wall(3).d, room.anchor);
  }
  return centre->allFinite();
}

bool RoomAnchor(const Map& map, const MapRoom& room, Eigen::Vector3d* anchor) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int count = 0;
  for (int wid : room.Walls()) {
    for (int mid : map.walls()[static_cast<size_t>(wid)].markers) {
      const MapMarker* m = map.FindMarker(mid);
      if (m && m->valid) sum += m->T_w_m.translation(), ++count;
    }
  }
  if (count == 0) return false;
  *anchor = sum / count;
  return true;
}

void RefitRooms(Map* map) {
  for (MapRoom& room : map->rooms()) {
    MapRoom moved = room;
    if (RoomAnchor(*map, room, &moved.anchor) && RoomCentreFromWalls(*map, moved, &moved.centre)) room = moved;
  }
}

int UpdateRooms(Map* map, const RoomDictionary& dictionary, const RoomOptions& o) {
  const double cos_max = std::cos(o.max_side_angle_deg * M_PI / 180.0);
  const double sin_max = std::sin(o.max_side_angle_deg * M_PI / 180.0);
  std::vector<MapRoom> formed;
  int changed = 0;
  for (const RoomEntry& entry : dictionary.rooms) {
    std::vector<const MapWall*> walls;
    for (const MapWall& w : map->walls()) {
      if (w.room == entry.id && !w.markers.empty()) walls.push_back(&w);
    }
    const MapWall* ref = Largest(walls);
    if (!ref) continue;
    MapRoom room;
    room.id = entry.id;
    room.name = entry.name;
    SplitSides(walls, ref->normal, cos_max, &room.sides[0], &room.sides[1]);
    if (entry.kind == RoomKind::kRoom) {
      std::vector<const MapWall*> across;
      for (const MapWall* w : walls) {
        if (std::abs(w->normal.dot(ref->normal)) <= sin_max) across.push_back(w);
      }
      if (const MapWall* ref2 = Largest(across)) SplitSides(across, ref2->normal, cos_max, &room.sides[2], &room.sides[3]);
    }
    for (auto& side : room.sides) {
      std::stable_sort(side.begin(), side.end(), [&](int a, int b) {
        return map->walls()[static_cast<size_t>(a)].markers.size() > map->walls()[static_cast<size_t>(b)].markers.size();
      });
    }
    const bool pair0 = !room.sides[0].empty() && !room.sides[1].empty();
    const bool pair1 = !room.sides[2].empty() && !room.sides[3].empty();
    if (pair0 && pair1) {
      room.shape = RoomShape::kFourWall;
    } else if (pair0 || pair1) {
      room.shape = RoomShape::kTwoWall;
      if (!pair0) std::swap(room.sides[0], room.sides[2]), std::swap(room.sides[1], room.sides[3]);
      room.sides[2].clear();
      room.sides[3].clear();
    } else {
      continue;  // no opposite walls yet
    }
    if (!RoomAnchor(*map, room, &room.anchor)) continue;
    const auto old = std::find_if(map->rooms().begin(), map->rooms().end(), [&](const MapRoom& r) { return r.id == entry.id; });
    const bool same = old != map->rooms().end() && old->shape == room.shape && old->sides == room.sides;
    if (same) {
      room.centre = old->centre;  // refined by the adjustment
    } else {
      if (!RoomCentreFromWalls(*map, room, &room.centre)) continue;
      ++changed;
    }
    formed.push_back(std::move(room));
  }
  changed += static_cast<int>(std::count_if(map->rooms().begin(), map->rooms().end(), [&](const MapRoom& r) {
    return std::none_of(formed.begin(), formed.end(), [&](const MapRoom& f) { return f.id == r.id; });
  }));
  map->rooms() = std::move(formed);
  return changed;
}

}  // namespace mhslam::slam
