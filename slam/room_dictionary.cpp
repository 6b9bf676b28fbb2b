#include "slam/room_dictionary.h"

#include <set>

#include <yaml-cpp/yaml.h>

#include "core/aruco_dictionary.h"
#include "core/error.h"
#include "core/file_util.h"

namespace mhslam::slam {
namespace {

[[noreturn]] void Fail(const std::string& name, const YAML::Node& at, const std::string& what) {
  const YAML::Mark m = at.Mark();
  throw InputError(name, m.line >= 0 ? m.line + 1 : 0, what);
}

}  // namespace

RoomDictionary ParseRoomDictionary(const std::string& text, const std::string& name) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(name, e.mark.line >= 0 ? e.mark.line + 1 : 0, "not valid YAML: " + e.msg);
  }
  if (!root.IsMap()) throw InputError(name, 0, "expected a map with dictionary, marker_size, rooms");
  RoomDictionary d;
  try {
    for (const auto& kv : root) {
      const std::string key = kv.first.as<std::string>();
      if (key == "dictionary") {
        d.dictionary = kv.second.as<std::string>();
        if (!FindArucoDictionary(d.dictionary)) Fail(name, kv.second, "dictionary: unknown ArUco dictionary '" + d.dictionary + "'");
      } else if (key == "marker_size") {
        d.marker_size = kv.second.as<double>();
        if (!(d.marker_size > 0.0 && d.marker_size < 10.0)) Fail(name, kv.second, "marker_size must be in (0, 10) metres");
      } else if (key == "rooms") {
        if (!kv.second.IsSequence()) Fail(name, kv.second, "rooms: expected a sequence");
        std::set<int> ids;
        for (const auto& r : kv.second) {
          RoomEntry e;
          for (const auto& f : r) {
            const std::string k = f.first.as<std::string>();
            if (k == "id") e.id = f.second.as<int>();
            else if (k == "name") e.name = f.second.as<std::string>();
            else if (k == "kind") {
              const std::string kind = f.second.as<std::string>();
              if (kind == "corridor") e.kind = RoomKind::kCorridor;
              else if (kind == "room") e.kind = RoomKind::kRoom;
              else Fail(name, f.second, "rooms: kind must be corridor or room, got '" + kind + "'");
            } else if (k == "markers") {
              e.markers = f.second.as<std::vector<int>>();
            } else {
              Fail(name, f.first, "rooms: unknown key '" + k + "' (expected id, name, kind, markers)");
            }
          }
          if (!ids.insert(e.id).second) Fail(name, r, "rooms: duplicate room id " + std::to_string(e.id));
          d.rooms.push_back(e);
        }
      } else {
        Fail(name, kv.first, "unknown key '" + key + "' (expected dictionary, marker_size, rooms)");
      }
    }
  } catch (const YAML::Exception& e) {
    throw InputError(name, e.mark.line >= 0 ? e.mark.line + 1 : 0, "unexpected value: " + e.msg);
  }
  return d;
}

RoomDictionary ReadRoomDictionary(const std::string& path) { return ParseRoomDictionary(ReadFile(path), path); }

}  // namespace mhslam::slam
