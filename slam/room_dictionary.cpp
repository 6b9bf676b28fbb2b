#include "slam/room_dictionary.h"

#include <algorithm>
#include <set>

#include <nlohmann/json.hpp>

#include <yaml-cpp/yaml.h>

#include "core/aruco_dictionary.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/yaml_reader.h"

namespace mhslam::slam {
namespace {

[[noreturn]] void Fail(const std::string& name, const YAML::Node& at, const std::string& what) {
  throw InputError(name, YamlLine(at), what);
}

int LineOf(const std::string& text, size_t byte) {
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(std::min(byte, text.size())), '\n'));
}

std::vector<int> IntList(const nlohmann::json& j, const std::string& name, const std::string& what) {
  std::vector<int> out;
  if (!j.is_array()) throw InputError(name, 0, what + ": expected a list of marker ids");
  for (const auto& v : j) {
    if (v.is_array()) {
      const auto inner = IntList(v, name, what);
      out.insert(out.end(), inner.begin(), inner.end());
    } else if (v.is_number_integer() && v.get<long long>() >= 0 && v.get<long long>() < 1000000) {
      out.push_back(v.get<int>());
    } else {
      throw InputError(name, 0, what + ": '" + v.dump() + "' is not a marker id");
    }
  }
  return out;
}

RoomDictionary ParseRoomDictionaryJson(const std::string& text, const std::string& name) {
  nlohmann::json root;
  try {
    root = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(name, LineOf(text, e.byte), std::string("not valid JSON: ") + e.what());
  }
  if (!root.is_object() || !root.contains("rooms") || !root["rooms"].is_array()) {
    throw InputError(name, 0, "expected a JSON object with \"rooms\": [{\"name\", \"markers\", \"doorMarkers\"}]");
  }
  RoomDictionary d;
  std::set<int> doors;
  for (const auto& r : root["rooms"]) {
    if (!r.is_object()) throw InputError(name, 0, "rooms: each room must be an object");
    RoomEntry e;
    e.id = static_cast<int>(d.rooms.size()) + 1;
    e.name = r.value("name", "room " + std::to_string(e.id));
    if (!r.contains("markers")) throw InputError(name, 0, "rooms: '" + e.name + "' has no \"markers\"");
    e.markers = IntList(r["markers"], name, "rooms: '" + e.name + "' markers");
    std::string lower = e.name;
    std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    e.kind = lower.find("corr") != std::string::npos || lower.find("hall") != std::string::npos ? RoomKind::kCorridor
                                                                                                 : RoomKind::kRoom;
    if (r.contains("doorMarkers")) {
      for (int id : IntList(r["doorMarkers"], name, "rooms: '" + e.name + "' doorMarkers")) doors.insert(id);
    }
    d.rooms.push_back(e);
  }
  if (root.contains("doors")) {
    if (!root["doors"].is_array()) throw InputError(name, 0, "doors: expected a list");
    for (const auto& door : root["doors"]) {
      if (!door.is_object() || !door.contains("marker") || !door["marker"].is_number_integer()) {
        throw InputError(name, 0, "doors: each door needs an integer \"marker\"");
      }
      doors.insert(door["marker"].get<int>());
    }
  }
  d.door_markers.assign(doors.begin(), doors.end());
  return d;
}

}  // namespace

bool RoomDictionary::IsDoorMarker(int id) const {
  return std::binary_search(door_markers.begin(), door_markers.end(), id);
}

RoomDictionary ParseRoomDictionary(const std::string& text, const std::string& name) {
  const size_t first = text.find_first_not_of(" \t\r\n");
  if (first != std::string::npos && text[first] == '{') return ParseRoomDictionaryJson(text, name);
  const YAML::Node root = ParseYaml(text, name);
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
