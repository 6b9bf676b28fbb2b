#include "slam/walls.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace mhslam::slam {
namespace {

int RoomOfMarker(const std::optional<RoomDictionary>& rooms, int marker) {
  if (!rooms) return -1;
  for (const RoomEntry& r : rooms->rooms) {
    if (std::find(r.markers.begin(), r.markers.end(), marker) != r.markers.end()) return r.id;
  }
  return -1;
}

bool Agrees(const MapWall& w, const MapMarker& m, double angle_deg, double offset_m) {
  const Eigen::Vector3d n = m.T_w_m.linear().col(2);
  const double cos_angle = std::clamp(n.dot(w.normal), -1.0, 1.0);
  return std::acos(cos_angle) <= angle_deg * M_PI / 180.0 &&
         std::abs(w.normal.dot(m.T_w_m.translation()) + w.d) <= offset_m;
}

// Whether marker m is within max_gap_m of one of the wall's markers.
bool NearMarker(const Map& map, const MapWall& w, const MapMarker& m, double max_gap_m) {
  return std::any_of(w.markers.begin(), w.markers.end(), [&](int id) {
    const MapMarker* other = map.FindMarker(id);
    return other && (other->T_w_m.translation() - m.T_w_m.translation()).norm() <= max_gap_m;
  });
}

bool Near(const Map& map, const MapWall& a, const MapWall& b, double max_gap_m) {
  return std::any_of(a.markers.begin(), a.markers.end(), [&](int id) {
    const MapMarker* m = map.FindMarker(id);
    return m && NearMarker(map, b, *m, max_gap_m);
  });
}

// Whether marker m may join (`factor` 1) or stay on (2) wall w: a wall of a dictionary
// room (w.room >= 0) has one wall a side, so room_max_offset_m; any other wall
// max_offset_m.
bool Fits(const MapWall& w, const MapMarker& m, const WallOptions& o, double factor) {
  return Agrees(w, m, factor * o.max_angle_deg, factor * (w.room >= 0 ? o.room_max_offset_m : o.max_offset_m));
}

// Walls that agree now that their markers were refined become one (a marker placed
// while the map had drifted started a wall of its own beside its true one;
// corridor_small: two pairs 25 cm apart then, 2-4 cm after the final optimisation):
// two walls of the same room (outside the dictionary's rooms, with markers within
// max_gap_m) merge when the markers of each would join the other (the joining
// thresholds). The lower id keeps the wall, refitted to all the markers.
int MergeWalls(Map* map, const WallOptions& o) {
  std::vector<MapWall>& walls = map->walls();
  int merged = 0;
  for (bool again = true; again;) {
    again = false;
    for (size_t i = 0; i < walls.size() && !again; ++i) {
      for (size_t j = i + 1; j < walls.size() && !again; ++j) {
        MapWall& a = walls[i];
        MapWall& b = walls[j];
        if (a.markers.empty() || b.markers.empty()) continue;
        if (a.room != b.room || (a.room < 0 && !Near(*map, a, b, o.max_gap_m))) continue;
        if (a.normal.dot(b.normal) < std::cos(o.max_angle_deg * M_PI / 180.0)) continue;
        auto agree = [&](const MapWall& w, const MapWall& with) {
          return std::all_of(w.markers.begin(), w.markers.end(), [&](int id) {
            const MapMarker* m = map->FindMarker(id);
            return m && m->valid && Fits(with, *m, o, 1.0);
          });
        };
        if (!agree(a, b) || !agree(b, a)) continue;
        a.markers.insert(a.markers.end(), b.markers.begin(), b.markers.end());
        std::sort(a.markers.begin(), a.markers.end());
        FitWall(*map, &a);
        b.markers.clear();
        ++merged;
        again = true;
      }
    }
  }
  return merged;
}

}  // namespace

void WallOptions::Check() const {
  if (!(max_angle_deg > 0.0 && max_angle_deg < 90.0)) throw InputError("wall max_angle_deg must be in (0, 90)");
  if (!(max_offset_m > 0.0) || !(max_gap_m > 0.0) || !(room_max_offset_m > 0.0)) {
    throw InputError("wall max_offset_m, room_max_offset_m and max_gap_m must be > 0");
  }
  if (!(sigma_angle_deg > 0.0) || !(sigma_offset_m > 0.0)) throw InputError("wall sigmas must be > 0");
  if (!(min_side_px >= 0.0) || !(full_weight_side_px > 0.0)) {
    throw InputError("wall min_side_px must be >= 0 and full_weight_side_px > 0");
  }
  if (!(point_sigma_m > 0.0) || !(point_max_distance_m > 0.0) || !(point_max_reach_m > 0.0)) {
    throw InputError("wall point_sigma_m, point_max_distance_m and point_max_reach_m must be > 0");
  }
}

double WallSigmaScale(double full_weight_side_px, double best_side_px) {
  return best_side_px >= full_weight_side_px ? 1.0 : full_weight_side_px / std::max(best_side_px, 1.0);
}

int WallOfPoint(const Map& map, const Eigen::Vector3d& position, double max_distance_m, double max_reach_m,
                const std::vector<int>* candidates) {
  double best = max_distance_m;
  int best_wall = -1;
  auto consider = [&](const MapWall& w) {
    if (w.markers.empty()) return;
    const double signed_distance = w.normal.dot(position) + w.d;
    if (std::abs(signed_distance) > best) return;
    const Eigen::Vector3d on_plane = position - signed_distance * w.normal;
    const bool reached = std::any_of(w.markers.begin(), w.markers.end(), [&](int id) {
      const MapMarker* m = map.FindMarker(id);
      return m && m->valid && (m->T_w_m.translation() - on_plane).norm() <= max_reach_m;
    });
    if (!reached) return;
    best = std::abs(signed_distance);
    best_wall = w.id;
  };
  if (candidates) {
    for (int id : *candidates) consider(map.walls()[static_cast<size_t>(id)]);
  } else {
    for (const MapWall& w : map.walls()) consider(w);
  }
  return best_wall;
}

std::vector<int> AssignPointsToWalls(const Map& map, double max_distance_m, double max_reach_m) {
  std::vector<int> wall_of(static_cast<size_t>(map.num_points()), -1);
  for (int p = 0; p < map.num_points(); ++p) {
    const MapPoint& mp = map.point(p);
    if (!mp.bad) wall_of[static_cast<size_t>(p)] = WallOfPoint(map, mp.position, max_distance_m, max_reach_m);
  }
  return wall_of;
}

bool FitWall(const Map& map, MapWall* w) {
  Eigen::Vector3d n = Eigen::Vector3d::Zero(), c = Eigen::Vector3d::Zero();
  int count = 0;
  for (int id : w->markers) {
    const MapMarker* m = map.FindMarker(id);
    if (!m || !m->valid) continue;
    n += m->T_w_m.linear().col(2);
    c += m->T_w_m.translation();
    ++count;
  }
  if (count == 0 || n.norm() < 1e-9) return false;
  w->normal = n.normalized();
  w->d = -w->normal.dot(c / count);
  return true;
}

int UpdateWalls(Map* map, const std::optional<RoomDictionary>& rooms, const WallOptions& o) {
  std::vector<MapWall>& walls = map->walls();
  int changed = 0;
  // Markers that drifted off their wall leave it (the wall is refitted to the rest).
  for (MapWall& w : walls) {
    const size_t before = w.markers.size();
    w.markers.erase(std::remove_if(w.markers.begin(), w.markers.end(),
                                   [&](int id) {
                                     const MapMarker* m = map->FindMarker(id);
                                     return !m || !m->valid ||
                                            (w.markers.size() > 1 && !Fits(w, *m, o, 2.0));
                                   }),
                    w.markers.end());
    if (w.markers.size() != before) {
      ++changed;
      FitWall(*map, &w);
    }
  }
  for (auto& [id, m] : map->markers()) {
    if (!m.valid || map->WallOfMarker(id) >= 0) continue;
    if (rooms && rooms->IsDoorMarker(id)) continue;  // on a door leaf, not on a wall
    if (map->MarkerBestSidePx(id) < o.min_side_px) continue;  // not seen well enough yet
    const int room = RoomOfMarker(rooms, id);
    MapWall* best = nullptr;
    double best_offset = 1e300;
    for (MapWall& w : walls) {
      if (w.markers.empty()) continue;
      if (w.room != room) continue;  // the dictionary says which room a marker is in
      if (!Fits(w, m, o, 1.0)) continue;
      if (room < 0 && !NearMarker(*map, w, m, o.max_gap_m)) continue;
      const double offset = std::abs(w.normal.dot(m.T_w_m.translation()) + w.d);
      if (offset < best_offset) {
        best_offset = offset;
        best = &w;
      }
    }
    if (!best) {
      // reuse an emptied wall's slot before growing the list
      auto empty = std::find_if(walls.begin(), walls.end(), [](const MapWall& w) { return w.markers.empty(); });
      if (empty == walls.end()) {
        walls.push_back(MapWall{});
        walls.back().id = static_cast<int>(walls.size()) - 1;
        empty = walls.end() - 1;
      }
      best = &*empty;
      best->room = room;
    }
    best->markers.push_back(id);
    std::sort(best->markers.begin(), best->markers.end());
    FitWall(*map, best);
    ++changed;
  }
  changed += MergeWalls(map, o);
  return changed;
}

}  // namespace mhslam::slam
