#include "eval/gt_map.h"

#include <yaml-cpp/yaml.h>

#include "core/error.h"
#include "core/file_util.h"

namespace mhslam::eval {
namespace {

Eigen::Vector3d Vec3(const YAML::Node& n, const std::string& path, const std::string& what) {
  if (!n.IsSequence() || n.size() != 3) {
    throw InputError(path, n.Mark().line + 1, what + ": expected [x, y, z]");
  }
  return {n[0].as<double>(), n[1].as<double>(), n[2].as<double>()};
}

}  // namespace

GtMap ReadGtMap(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::Load(ReadFile(path));
  } catch (const YAML::Exception& e) {
    throw InputError(path, e.mark.line + 1, "not valid YAML: " + e.msg);
  }
  GtMap map;
  try {
    for (const auto& w : root["walls"]) {
      GtWall wall;
      wall.id = w["id"].as<std::string>();
      const auto p = w["plane"].as<std::vector<double>>();
      if (p.size() != 4) throw InputError(path, w.Mark().line + 1, "walls: plane must be [nx, ny, nz, d]");
      wall.plane = Eigen::Vector4d(p[0], p[1], p[2], p[3]);
      if (std::abs(wall.plane.head<3>().norm() - 1.0) > 1e-6) {
        throw InputError(path, w.Mark().line + 1, "walls: the plane normal of '" + wall.id + "' is not unit");
      }
      for (const auto& c : w["polygon"]) wall.polygon.push_back(Vec3(c, path, "walls: polygon"));
      if (wall.polygon.size() < 3) throw InputError(path, w.Mark().line + 1, "walls: polygon needs >= 3 corners");
      if (w["markers"]) wall.markers = w["markers"].as<std::vector<int>>();
      map.walls.push_back(wall);
    }
    for (const auto& m : root["markers"]) {
      GtMarker marker;
      marker.id = m["id"].as<int>();
      marker.size = m["size"].as<double>();
      marker.wall = m["wall"].as<std::string>();
      const Eigen::Vector3d t = Vec3(m["T_w_m"]["t"], path, "markers: T_w_m.t");
      const auto q = m["T_w_m"]["q_xyzw"].as<std::vector<double>>();
      if (q.size() != 4) throw InputError(path, m.Mark().line + 1, "markers: q_xyzw must have 4 values");
      marker.T_w_m = PoseFromPositionQuatXYZW(t, q[0], q[1], q[2], q[3]);
      map.markers.push_back(marker);
    }
    for (const auto& r : root["rooms"]) {
      GtRoom room;
      room.id = r["id"].as<int>();
      room.name = r["name"].as<std::string>();
      room.kind = r["kind"].as<std::string>();
      room.centre = Vec3(r["centre"], path, "rooms: centre");
      room.walls = r["walls"].as<std::vector<std::string>>();
      map.rooms.push_back(room);
    }
  } catch (const YAML::Exception& e) {
    throw InputError(path, e.mark.line + 1, "unexpected or missing value: " + e.msg);
  }
  return map;
}

std::vector<WallPlane> GtWallPlanes(const GtMap& map, double step) {
  std::vector<WallPlane> out;
  for (const GtWall& w : map.walls) {
    WallPlane p;
    p.id = w.id;
    p.normal = w.plane.head<3>();
    p.d = w.plane[3];
    p.markers = w.markers;
    for (const auto& c : w.polygon) p.centre += c;
    p.centre /= static_cast<double>(w.polygon.size());
    // samples on the rectangle spanned by corner 0 -> 1 and corner 0 -> 3
    if (w.polygon.size() == 4) {
      const Eigen::Vector3d a = w.polygon[1] - w.polygon[0], b = w.polygon[3] - w.polygon[0];
      for (double s = 0.5 * step; s < a.norm(); s += step) {
        for (double z = 0.5 * step; z < b.norm(); z += step) {
          p.samples.push_back(w.polygon[0] + s * a.normalized() + z * b.normalized());
        }
      }
    }
    out.push_back(p);
  }
  return out;
}

}  // namespace mhslam::eval
