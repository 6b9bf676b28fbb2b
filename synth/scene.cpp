#include "synth/scene.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "core/error.h"
#include "core/aruco_dictionary.h"
#include "core/room_geometry.h"

namespace mhslam::synth {
namespace {

constexpr double kMarkerOffset = 0.0005;  // metres in front of the wall (a printed sheet)

double AxisCoordinate(const WallGeometry& w, const Eigen::Vector3d& p) { return w.axis.dot(p); }

// Is `w` the other face of `o`: on the same floor-plan line, facing the other way?
bool FacingOnSameLine(const WallGeometry& w, const WallGeometry& o) {
  return w.normal.dot(o.normal) < -0.999 && std::abs(w.plan_d + o.plan_d) < 0.01;
}

std::string Fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

}  // namespace

const char* WallSideName(WallSide side) {
  switch (side) {
    case WallSide::kSouth: return "south";
    case WallSide::kNorth: return "north";
    case WallSide::kWest: return "west";
    case WallSide::kEast: return "east";
  }
  return "?";
}

std::optional<WallSide> ParseWallSide(const std::string& name) {
  if (name == "south") return WallSide::kSouth;
  if (name == "north") return WallSide::kNorth;
  if (name == "west") return WallSide::kWest;
  if (name == "east") return WallSide::kEast;
  return std::nullopt;
}

const char* TextureFamilyName(TextureFamily family) {
  switch (family) {
    case TextureFamily::kPlaster: return "plaster";
    case TextureFamily::kPosters: return "posters";
    case TextureFamily::kDoor: return "door";
    case TextureFamily::kBrick: return "brick";
    case TextureFamily::kWood: return "wood";
    case TextureFamily::kNoise: return "noise";
    case TextureFamily::kCeiling: return "ceiling";
    case TextureFamily::kFloorTiles: return "tiles";
    case TextureFamily::kPanelling: return "panelling";
    case TextureFamily::kSpeckle: return "speckle";
  }
  return "?";
}

std::optional<TextureFamily> ParseTextureFamily(const std::string& name) {
  for (TextureFamily f : {TextureFamily::kPlaster, TextureFamily::kPosters, TextureFamily::kDoor,
                          TextureFamily::kBrick, TextureFamily::kWood, TextureFamily::kNoise,
                          TextureFamily::kCeiling, TextureFamily::kFloorTiles, TextureFamily::kPanelling,
                          TextureFamily::kSpeckle}) {
    if (name == TextureFamilyName(f)) return f;
  }
  return std::nullopt;
}

const Material* Scene::FindMaterial(const std::string& name) const {
  for (const Material& m : materials) {
    if (m.name == name) return &m;
  }
  return nullptr;
}

const Space* Scene::FindSpace(const std::string& id) const {
  for (const Space& s : spaces) {
    if (s.id == id) return &s;
  }
  return nullptr;
}

const WallGeometry* SceneGeometry::FindWall(const std::string& id) const {
  for (const WallGeometry& w : walls) {
    if (w.id == id) return &w;
  }
  return nullptr;
}

std::string SurfaceAt(const Scene& scene, const SceneGeometry& geometry, const Eigen::Vector3d& p, double tolerance_m) {
  for (const MarkerGeometry& m : geometry.markers) {
    const Eigen::Vector3d q = m.T_w_m.inverse() * p;
    if (std::abs(q.z()) < tolerance_m && std::abs(q.x()) < 0.75 * m.size && std::abs(q.y()) < 0.75 * m.size) return "marker";
  }
  if (p.z() < tolerance_m) return "floor";
  for (const Space& sp : scene.spaces) {
    const bool over = p.x() >= sp.min.x() && p.x() <= sp.max.x() && p.y() >= sp.min.y() && p.y() <= sp.max.y();
    if (over && std::abs(p.z() - sp.height) < tolerance_m) return "ceiling";
  }
  for (const WallGeometry& w : geometry.walls) {
    if (w.open || std::abs(w.normal.dot(p) + w.d) >= tolerance_m) continue;
    const double along = w.axis.dot(p - w.origin), z = p.z();
    for (const Eigen::Vector4d& r : w.SolidRects()) {
      if (along >= r[0] - tolerance_m && along <= r[1] + tolerance_m && z >= r[2] - tolerance_m && z <= r[3] + tolerance_m) {
        return "wall " + (w.material ? *w.material : std::string("?"));
      }
    }
  }
  return "";
}

std::vector<Eigen::Vector4d> WallGeometry::SolidRects() const {
  std::vector<Eigen::Vector4d> rects;
  if (open) return rects;
  std::vector<Eigen::Vector4d> doors = openings;
  std::sort(doors.begin(), doors.end(), [](const auto& a, const auto& b) { return a[0] < b[0]; });
  double s = 0.0;
  for (const Eigen::Vector4d& o : doors) {
    if (o[0] > s) rects.emplace_back(s, o[0], 0.0, height);
    const double s0 = std::max(s, o[0]);
    if (o[1] > s0 && o[3] < height) rects.emplace_back(s0, o[1], o[3], height);
    s = std::max(s, o[1]);
  }
  if (s < length) rects.emplace_back(s, length, 0.0, height);
  return rects;
}

std::array<Eigen::Vector3d, 4> MarkerCornersInMarker(double size) {
  const double h = 0.5 * size;
  return {Eigen::Vector3d(-h, h, 0), Eigen::Vector3d(h, h, 0), Eigen::Vector3d(h, -h, 0),
          Eigen::Vector3d(-h, -h, 0)};
}

SceneGeometry BuildGeometry(const Scene& scene) {
  SceneGeometry g;
  for (const Space& sp : scene.spaces) {
    for (WallSide side : {WallSide::kSouth, WallSide::kNorth, WallSide::kWest, WallSide::kEast}) {
      WallGeometry w;
      w.space = sp.id;
      w.side = side;
      w.id = sp.id + "/" + WallSideName(side);
      w.height = sp.height;
      w.material = &sp.materials.Wall(side);
      switch (side) {
        case WallSide::kSouth:
          w.origin = {sp.min.x(), sp.min.y(), 0};
          w.axis = Eigen::Vector3d::UnitX();
          w.normal = Eigen::Vector3d::UnitY();
          w.length = sp.max.x() - sp.min.x();
          break;
        case WallSide::kNorth:
          w.origin = {sp.min.x(), sp.max.y(), 0};
          w.axis = Eigen::Vector3d::UnitX();
          w.normal = -Eigen::Vector3d::UnitY();
          w.length = sp.max.x() - sp.min.x();
          break;
        case WallSide::kWest:
          w.origin = {sp.min.x(), sp.min.y(), 0};
          w.axis = Eigen::Vector3d::UnitY();
          w.normal = Eigen::Vector3d::UnitX();
          w.length = sp.max.y() - sp.min.y();
          break;
        case WallSide::kEast:
          w.origin = {sp.max.x(), sp.min.y(), 0};
          w.axis = Eigen::Vector3d::UnitY();
          w.normal = -Eigen::Vector3d::UnitX();
          w.length = sp.max.y() - sp.min.y();
          break;
      }
      w.plan_d = -w.normal.dot(w.origin);
      w.origin += kWallHalfThickness * w.normal;
      w.d = -w.normal.dot(w.origin);
      w.open = std::find(sp.open.begin(), sp.open.end(), side) != sp.open.end();
      g.walls.push_back(w);
    }
  }
  // Doors: cut into their own wall and into every coplanar wall facing the other way.
  for (const Space& sp : scene.spaces) {
    for (const Door& door : sp.doors) {
      const std::string own_id = sp.id + "/" + WallSideName(door.wall);
      const WallGeometry* own = g.FindWall(own_id);
      MHSLAM_CHECK(own != nullptr, "door wall " << own_id);
      const WallGeometry own_wall = *own;  // g.walls is modified below
      for (WallGeometry& w : g.walls) {
        if (w.id != own_id && !FacingOnSameLine(w, own_wall)) continue;
        const double centre = door.along - AxisCoordinate(w, w.origin);
        const double s0 = std::max(0.0, centre - 0.5 * door.width);
        const double s1 = std::min(w.length, centre + 0.5 * door.width);
        if (s1 <= s0) continue;
        w.openings.emplace_back(s0, s1, 0.0, std::min(door.height, w.height));
      }
    }
  }
  // An open wall opens the coplanar, facing part of a neighbour's wall too.
  const size_t n_walls = g.walls.size();
  for (size_t i = 0; i < n_walls; ++i) {
    if (!g.walls[i].open) continue;
    const WallGeometry& o = g.walls[i];
    for (WallGeometry& w : g.walls) {
      if (w.open || !FacingOnSameLine(w, o)) continue;
      const double base = AxisCoordinate(w, w.origin), obase = AxisCoordinate(o, o.origin);
      const double s0 = std::max(0.0, obase - base), s1 = std::min(w.length, obase + o.length - base);
      if (s1 > s0) w.openings.emplace_back(s0, s1, 0.0, w.height);
    }
  }
  // Markers.
  for (const Marker& m : scene.markers) {
    const WallGeometry* w = g.FindWall(m.wall);
    if (!w) continue;  // Scene::Check reports it
    MarkerGeometry mg;
    mg.id = m.id;
    mg.size = m.size;
    mg.wall = m.wall;
    const Eigen::Vector3d x = (-w->normal).cross(Eigen::Vector3d::UnitZ());
    mg.T_w_m = Pose3::Identity();
    mg.T_w_m.linear().col(0) = x;
    mg.T_w_m.linear().col(1) = Eigen::Vector3d::UnitZ();
    mg.T_w_m.linear().col(2) = w->normal;
    mg.T_w_m.translation() =
        w->Point(m.along - AxisCoordinate(*w, w->origin), m.height) + kMarkerOffset * w->normal;
    const auto corners_m = MarkerCornersInMarker(m.size);
    for (int k = 0; k < 4; ++k) mg.corners_w[k] = mg.T_w_m * corners_m[k];
    g.markers.push_back(mg);
  }
  // Rooms: centres from the true planes (see RoomGeometry).
  for (const Room& r : scene.rooms) {
    RoomGeometry rg;
    rg.id = r.id;
    rg.name = r.name;
    rg.kind = r.kind;
    rg.walls = r.walls;
    Eigen::Vector3d marker_sum = Eigen::Vector3d::Zero();
    for (const MarkerGeometry& mg : g.markers) {
      if (std::find(r.walls.begin(), r.walls.end(), mg.wall) != r.walls.end()) {
        rg.markers.push_back(mg.id);
        marker_sum += mg.T_w_m.translation();
      }
    }
    // Centres by core/room_geometry.h; c is the mean of the room's markers.
    std::vector<const WallGeometry*> ws;
    for (const std::string& id : r.walls) ws.push_back(g.FindWall(id));
    const bool all = std::all_of(ws.begin(), ws.end(), [](const WallGeometry* w) { return w != nullptr; });
    if (!all || ws.empty()) {
      g.rooms.push_back(rg);
      continue;
    }
    const Eigen::Vector3d c = rg.markers.empty() ? ws[0]->Point(0.5 * ws[0]->length, 1.0)
                                                 : Eigen::Vector3d(marker_sum / rg.markers.size());
    if (r.kind == RoomKind::kCorridor && ws.size() == 2) {
      rg.centre = TwoWallRoomCentre(ws[0]->normal, ws[0]->d, ws[1]->normal, ws[1]->d, c);
    } else if (r.kind == RoomKind::kRoom && ws.size() == 4) {
      const auto p = FourWallPairs({ws[0]->normal, ws[1]->normal, ws[2]->normal, ws[3]->normal});
      const WallGeometry &a = *ws[p[0]], &b = *ws[p[1]], &e = *ws[p[2]], &f = *ws[p[3]];
      rg.centre = FourWallRoomCentre(a.normal, a.d, b.normal, b.d, e.normal, e.d, f.normal, f.d, c);
    }
    g.rooms.push_back(rg);
  }
  return g;
}

namespace {

[[noreturn]] void Fail(const Scene& scene, int line, const std::string& what) { throw InputError(scene.source, line, what); }
[[noreturn]] void Fail(const Scene& scene, const std::string& block, const std::string& what) {
  Fail(scene, scene.LineOf(block), what);
}

bool Overlap(double a0, double a1, double b0, double b1) { return a0 < b1 && b0 < a1; }

}  // namespace

void Scene::Check() const {
  if (spaces.empty()) Fail(*this, "spaces", "the scene has no spaces");
  std::set<std::string> ids;
  for (const Space& sp : spaces) {
    const std::string where = "space '" + sp.id + "': ";
    if (sp.id.empty() || sp.id.find('/') != std::string::npos) Fail(*this, sp.line, where + "id must be non-empty, without '/'");
    if (!ids.insert(sp.id).second) Fail(*this, sp.line, where + "duplicate space id");
    if (!(sp.max.x() > sp.min.x() && sp.max.y() > sp.min.y())) Fail(*this, sp.line, where + "max must exceed min in x and y");
    if (!(sp.height > 0.5 && sp.height < 20.0)) Fail(*this, sp.line, where + "height must be in (0.5, 20) m, got " + Fmt(sp.height));
    for (const std::string* m : {&sp.materials.walls, &sp.materials.floor, &sp.materials.ceiling, &sp.materials.wall[0],
                                 &sp.materials.wall[1], &sp.materials.wall[2], &sp.materials.wall[3]}) {
      if (!m->empty() && !FindMaterial(*m)) Fail(*this, sp.line, where + "unknown material '" + *m + "'");
    }
    for (const Door& door : sp.doors) {
      const bool along_x = door.wall == WallSide::kSouth || door.wall == WallSide::kNorth;
      const double lo = along_x ? sp.min.x() : sp.min.y(), hi = along_x ? sp.max.x() : sp.max.y();
      if (!(door.width > 0.3 && door.height > 0.5)) Fail(*this, door.line, where + "a door must be wider than 0.3 m and higher than 0.5 m");
      if (door.along - 0.5 * door.width < lo - 1e-9 || door.along + 0.5 * door.width > hi + 1e-9) {
        Fail(*this, door.line, where + "door at " + Fmt(door.along) + " (width " + Fmt(door.width) + ") is off its " +
                        WallSideName(door.wall) + " wall [" + Fmt(lo) + ", " + Fmt(hi) + "]");
      }
      if (door.height > sp.height) Fail(*this, door.line, where + "door higher than the space");
    }
  }
  for (const Material& m : materials) {
    if (!(m.tile_m > 0.0) || !(m.contrast >= 0.0) || (m.color.array() < 0.0).any() || (m.color.array() > 1.0).any()) {
      Fail(*this, m.line, "material '" + m.name + "': tile_m must be > 0, contrast >= 0, color in [0, 1]");
    }
  }
  const auto dict = FindArucoDictionary(marker_options.dictionary);
  if (!dict) Fail(*this, "markers", "markers: unknown dictionary '" + marker_options.dictionary + "'");
  if (!(marker_options.margin_cells >= 1.5)) {
    Fail(*this, "markers", "markers: margin_cells must be >= 1.5 (OpenCV 4.6 misses many markers with 1 cell on grey walls)");
  }
  const SceneGeometry g = BuildGeometry(*this);
  std::set<int> marker_ids;
  const int cells = dict->cells();
  for (const Marker& m : markers) {
    const std::string where = "marker " + std::to_string(m.id) + ": ";
    if (m.id < 0 || m.id >= dict->size) {
      Fail(*this, m.line, where + "id outside " + marker_options.dictionary + " (0.." + std::to_string(dict->size - 1) + ")");
    }
    if (!marker_ids.insert(m.id).second) Fail(*this, m.line, where + "duplicate marker id");
    if (!(m.size > 0.02 && m.size < 2.0)) Fail(*this, m.line, where + "size must be in (0.02, 2) m");
    const WallGeometry* w = g.FindWall(m.wall);
    if (!w) Fail(*this, m.line, where + "unknown wall '" + m.wall + "' (expected space_id/south|north|west|east)");
    if (w->open) Fail(*this, m.line, where + "wall '" + m.wall + "' is open (no wall there)");
    const double half = 0.5 * m.size * (1.0 + 2.0 * marker_options.margin_cells / cells);  // with margin
    const double s = m.along - w->axis.dot(w->origin);
    if (s - half < 0.0 || s + half > w->length || m.height - half < 0.0 || m.height + half > w->height) {
      Fail(*this, m.line, where + "off its wall '" + m.wall + "' (centre " + Fmt(s) + " m along, " + Fmt(m.height) +
                      " m up; the wall is " + Fmt(w->length) + " x " + Fmt(w->height) + " m)");
    }
    for (const Eigen::Vector4d& o : w->openings) {
      if (Overlap(s - half, s + half, o[0], o[1]) && Overlap(m.height - half, m.height + half, o[2], o[3])) {
        Fail(*this, m.line, where + "lies in a door opening of '" + m.wall + "'");
      }
    }
    for (const Marker& other : markers) {
      if (&other == &m || other.wall != m.wall) continue;
      const double oh = 0.5 * other.size * (1.0 + 2.0 * marker_options.margin_cells / cells);
      const double os = other.along - w->axis.dot(w->origin);
      if (Overlap(s - half, s + half, os - oh, os + oh) && Overlap(m.height - half, m.height + half, other.height - oh, other.height + oh)) {
        Fail(*this, m.line, where + "overlaps marker " + std::to_string(other.id) + " on '" + m.wall + "'");
      }
    }
  }
  std::set<int> room_ids;
  for (const Room& r : rooms) {
    const std::string where = "room " + std::to_string(r.id) + " ('" + r.name + "'): ";
    if (!room_ids.insert(r.id).second) Fail(*this, r.line, where + "duplicate room id");
    std::vector<const WallGeometry*> ws;
    for (const std::string& id : r.walls) {
      const WallGeometry* w = g.FindWall(id);
      if (!w) Fail(*this, r.line, where + "unknown wall '" + id + "'");
      ws.push_back(w);
    }
    if (r.kind == RoomKind::kCorridor) {
      if (ws.size() != 2 || ws[0]->normal.dot(ws[1]->normal) > -0.999) {
        Fail(*this, r.line, where + "a corridor needs exactly two parallel, facing walls");
      }
    } else {
      int xs = 0, ys = 0;
      for (const WallGeometry* w : ws) (std::abs(w->normal.x()) > 0.5 ? xs : ys)++;
      if (ws.size() != 4 || xs != 2 || ys != 2) Fail(*this, r.line, where + "a room needs four walls, two facing pairs");
    }
  }
  camera.calibration.Check(source + " (camera)");
  if (!(camera.exposure_s > 0.0 && camera.exposure_s < 0.5)) Fail(*this, "camera", "camera: exposure_s must be in (0, 0.5) s");
  if (!(camera.readout_s >= 0.0 && camera.readout_s < 1.0 / camera.calibration.fps)) {
    Fail(*this, "camera", "camera: readout_s must be in [0, 1/fps) s");
  }
  if (render.spp < 1 || render.spp > 64) Fail(*this, "render", "render: spp must be in 1..64");
  if (!(sensor.gamma > 0.0) || !(sensor.full_well_e > 0.0) || !(sensor.read_noise_e >= 0.0) ||
      !(sensor.vignetting >= 0.0 && sensor.vignetting < 1.0) || !(sensor.gain > 0.0)) {
    Fail(*this, "sensor", "sensor: gamma, gain and full_well_e must be > 0, read_noise_e >= 0, vignetting in [0, 1)");
  }
  const LightingOptions& l = lighting;
  if (!(l.ambient >= 0.0) || !(l.fixture_spacing >= 0.0) || !(l.fixture_intensity >= 0.0)) {
    Fail(*this, "lighting", "lighting: ambient, fixture_spacing (0: no fixtures) and fixture_intensity must be >= 0");
  }
  for (size_t i = 0; i < l.lights.size(); ++i) {
    if (!(l.lights[i].intensity >= 0.0) || !l.lights[i].position.allFinite()) {
      Fail(*this, "lighting", "lighting: light " + std::to_string(i + 1) + ": intensity must be >= 0 and the position finite");
    }
  }
  const LidarOptions& ld = lidar;
  if (ld.channels < 1 || ld.channels > 256) Fail(*this, "lidar", "lidar: channels must be in 1..256, got " + std::to_string(ld.channels));
  if (!(ld.fov_deg >= 0.0 && ld.fov_deg < 180.0)) Fail(*this, "lidar", "lidar: fov_deg must be in [0, 180), got " + Fmt(ld.fov_deg));
  if (!(ld.azimuth_step_deg >= 0.01 && ld.azimuth_step_deg <= 45.0)) {
    Fail(*this, "lidar", "lidar: azimuth_step_deg must be in [0.01, 45], got " + Fmt(ld.azimuth_step_deg));
  }
  if (!(ld.rate_hz > 0.0 && ld.rate_hz <= 100.0)) Fail(*this, "lidar", "lidar: rate_hz must be in (0, 100], got " + Fmt(ld.rate_hz));
  if (!(ld.range_noise >= 0.0 && ld.range_noise < 1.0)) Fail(*this, "lidar", "lidar: range_noise must be in [0, 1) m, got " + Fmt(ld.range_noise));
  if (!(ld.dropout >= 0.0 && ld.dropout < 1.0)) Fail(*this, "lidar", "lidar: dropout must be in [0, 1), got " + Fmt(ld.dropout));
  if (!(ld.max_range > 0.0)) Fail(*this, "lidar", "lidar: max_range must be > 0 m, got " + Fmt(ld.max_range));
  if (!(ld.height > 0.0)) Fail(*this, "lidar", "lidar: height must be > 0 m, got " + Fmt(ld.height));
  const TrajectoryOptions& t = trajectory;
  if (t.waypoints.empty() || !t.waypoints.front().xy) Fail(*this, "trajectory", "trajectory: the first waypoint must be a position (xy)");
  if (!(t.speed > 0.0 && t.speed < 5.0) || !(t.acceleration > 0.0) || !(t.yaw_rate_deg > 0.0)) {
    Fail(*this, "trajectory", "trajectory: speed must be in (0, 5) m/s, acceleration and yaw_rate_deg > 0");
  }
  for (size_t i = 0; i < t.waypoints.size(); ++i) {
    const Waypoint& w = t.waypoints[i];
    const int kinds = (w.xy ? 1 : 0) + (w.turn_deg ? 1 : 0) + (w.pause_s ? 1 : 0);
    if (kinds != 1) Fail(*this, w.line, "trajectory: waypoint " + std::to_string(i + 1) + " must have exactly one of xy, turn_deg, pause_s");
    if (w.speed && !(*w.speed > 0.0 && *w.speed < 5.0)) Fail(*this, w.line, "trajectory: waypoint " + std::to_string(i + 1) + ": speed must be in (0, 5) m/s");
    if (w.pause_s && !(*w.pause_s >= 0.0)) Fail(*this, w.line, "trajectory: waypoint " + std::to_string(i + 1) + ": pause_s must be >= 0");
  }
  if (!(t.mount_height > 0.05)) Fail(*this, "trajectory", "trajectory: mount_height must be > 0.05 m");
  if (!(duration_s >= 0.0)) Fail(*this, "duration_s", "duration_s must be >= 0");
}

}  // namespace mhslam::synth
