#include "synth/scene_io.h"

#include <algorithm>
#include <functional>
#include <set>

#include <yaml-cpp/yaml.h>

#include "core/error.h"
#include "core/yaml_reader.h"
#include "core/file_util.h"
#include "synth/motion.h"

namespace mhslam::synth {
namespace {

using Node = YamlMap;

int LineOf(const Node& n) { return YamlLine(n.yaml()); }

Material ReadMaterial(Node n) {
  n.ExpectMap();
  Material m;
  m.line = LineOf(n);
  m.name = n.Required<std::string>("name");
  n.GetEnum<TextureFamily>("family", &m.family, ParseTextureFamily, "plaster, posters, door, brick, wood, noise, ceiling, tiles, panelling, speckle");
  n.Get("color", &m.color);
  n.Get("contrast", &m.contrast);
  n.Get("tile_m", &m.tile_m);
  n.Get("seed", &m.seed);
  n.Done();
  return m;
}

Space ReadSpace(Node n) {
  n.ExpectMap();
  Space s;
  s.line = LineOf(n);
  s.id = n.Required<std::string>("id");
  n.GetEnum<SpaceKind>("kind", &s.kind, [](const std::string& k) -> std::optional<SpaceKind> {
    if (k == "corridor") return SpaceKind::kCorridor;
    if (k == "room") return SpaceKind::kRoom;
    if (k == "landing") return SpaceKind::kLanding;
    return std::nullopt;
  }, "corridor, room, landing");
  s.min = n.Required<Eigen::Vector2d>("min");
  s.max = n.Required<Eigen::Vector2d>("max");
  n.Get("height", &s.height);
  if (n.Has("materials")) {
    Node m = n.Child("materials");
    m.Get("walls", &s.materials.walls);
    m.Get("floor", &s.materials.floor);
    m.Get("ceiling", &s.materials.ceiling);
    for (WallSide side : {WallSide::kSouth, WallSide::kNorth, WallSide::kWest, WallSide::kEast}) {
      m.Get(WallSideName(side), &s.materials.wall[static_cast<int>(side)]);
    }
    m.Done();
  }
  if (n.Has("open")) {
    for (const std::string& side : n.Convert<std::vector<std::string>>(n.Raw("open"), "open")) {
      const auto w = ParseWallSide(side);
      if (!w) n.Fail(n.Raw("open"), "open", "'" + side + "' is not one of south, north, west, east");
      s.open.push_back(*w);
    }
  }
  if (n.Has("doors")) {
    for (Node d : n.Items("doors")) {
      d.ExpectMap();
      Door door;
      door.line = LineOf(d);
      const std::string side = d.Required<std::string>("wall");
      const auto w = ParseWallSide(side);
      if (!w) d.Fail(d.Raw("wall"), "wall", "'" + side + "' is not one of south, north, west, east");
      door.wall = *w;
      door.along = d.Required<double>("along");
      d.Get("width", &door.width);
      d.Get("height", &door.height);
      d.Done();
      s.doors.push_back(door);
    }
  }
  n.Done();
  return s;
}

Waypoint ReadWaypoint(Node n) {
  Waypoint w;
  w.line = LineOf(n);
  if (n.yaml().IsSequence()) {  // shorthand: [x, y]
    w.xy = n.Convert<Eigen::Vector2d>(n.yaml(), "");
    return w;
  }
  n.ExpectMap();
  n.Get("xy", &w.xy);
  n.Get("turn_deg", &w.turn_deg);
  n.Get("pause_s", &w.pause_s);
  n.Get("speed", &w.speed);
  n.Done();
  return w;
}

void ReadCamera(Node n, CameraOptions* c) {
  CameraCalibration& k = c->calibration;
  n.Get("width", &k.image_width);
  n.Get("height", &k.image_height);
  n.Get("fps", &k.fps);
  n.Get("fx", &k.fx);
  n.Get("fy", &k.fy);
  n.Get("cx", &k.cx);
  n.Get("cy", &k.cy);
  if (n.Has("distortion")) {
    const YAML::Node d = n.Raw("distortion");
    if (!d.IsSequence() || d.size() != 5) n.Fail(d, "distortion", "expected [k1, k2, p1, p2, k3]");
    for (int i = 0; i < 5; ++i) k.distortion[i] = n.Convert<double>(d[i], "distortion");
  }
  n.Get("exposure_s", &c->exposure_s);
  n.Get("readout_s", &c->readout_s);
  if (c->readout_s > 0.0) k.rolling_shutter_line_s = c->readout_s / std::max(1, k.image_height - 1);
  n.Done();
}

Scene ReadScene(const YAML::Node& root, const std::string& name) {
  Node top(root, "", name);
  top.ExpectMap();
  Scene scene;
  scene.source = name;
  scene.name = top.Required<std::string>("name");
  for (auto it = root.begin(); it != root.end(); ++it) scene.lines[it->first.Scalar()] = YamlLine(it->first);
  top.Get("duration_s", &scene.duration_s);
  scene.materials = DefaultMaterials();
  if (top.Has("materials")) {
    for (Node m : top.Items("materials")) {
      Material mat = ReadMaterial(m);
      auto it = std::find_if(scene.materials.begin(), scene.materials.end(), [&](const Material& x) { return x.name == mat.name; });
      if (it != scene.materials.end()) *it = mat; else scene.materials.push_back(mat);
    }
  }
  for (Node s : top.Items("spaces")) scene.spaces.push_back(ReadSpace(s));
  if (top.Has("markers")) {
    Node m = top.Child("markers");
    m.Get("dictionary", &scene.marker_options.dictionary);
    m.Get("size", &scene.marker_options.size);
    m.Get("margin_cells", &scene.marker_options.margin_cells);
    if (m.Has("list")) {
      for (Node e : m.Items("list")) {
        e.ExpectMap();
        Marker marker;
        marker.line = LineOf(e);
        marker.size = scene.marker_options.size;
        marker.id = e.Required<int>("id");
        marker.wall = e.Required<std::string>("wall");
        marker.along = e.Required<double>("along");
        e.Get("height", &marker.height);
        e.Get("size", &marker.size);
        e.Done();
        scene.markers.push_back(marker);
      }
    }
    m.Done();
  }
  if (top.Has("rooms")) {
    for (Node r : top.Items("rooms")) {
      r.ExpectMap();
      Room room;
      room.line = LineOf(r);
      room.id = r.Required<int>("id");
      r.Get("name", &room.name);
      r.GetEnum<RoomKind>("kind", &room.kind, [](const std::string& k) -> std::optional<RoomKind> {
        if (k == "corridor") return RoomKind::kCorridor;
        if (k == "room") return RoomKind::kRoom;
        return std::nullopt;
      }, "corridor, room");
      room.walls = r.Required<std::vector<std::string>>("walls");
      r.Done();
      scene.rooms.push_back(room);
    }
  }
  if (top.Has("camera")) ReadCamera(top.Child("camera"), &scene.camera);
  if (top.Has("sensor")) {
    Node s = top.Child("sensor");
    SensorOptions& o = scene.sensor;
    s.Get("enabled", &o.enabled);
    s.Get("gain", &o.gain);
    s.Get("full_well_e", &o.full_well_e);
    s.Get("read_noise_e", &o.read_noise_e);
    s.Get("gamma", &o.gamma);
    s.Get("vignetting", &o.vignetting);
    s.Get("motion_blur", &o.motion_blur);
    s.Get("rolling_shutter", &o.rolling_shutter);
    s.Get("grey", &o.grey);
    s.Done();
  }
  if (top.Has("render")) {
    Node r = top.Child("render");
    r.Get("spp", &scene.render.spp);
    r.Get("seed", &scene.render.seed);
    r.Get("threads", &scene.render.threads);
    r.Done();
  }
  if (top.Has("lighting")) {
    Node l = top.Child("lighting");
    l.Get("ambient", &scene.lighting.ambient);
    l.Get("fixture_spacing", &scene.lighting.fixture_spacing);
    l.Get("fixture_intensity", &scene.lighting.fixture_intensity);
    if (l.Has("lights")) {
      for (Node e : l.Items("lights")) {
        e.ExpectMap();
        Light light;
        light.position = e.Required<Eigen::Vector3d>("position");
        e.Get("intensity", &light.intensity);
        e.Done();
        scene.lighting.lights.push_back(light);
      }
    }
    l.Done();
  }
  {
    Node t = top.Child("trajectory");
    TrajectoryOptions& o = scene.trajectory;
    t.Get("speed", &o.speed);
    t.Get("acceleration", &o.acceleration);
    t.Get("yaw_rate_deg", &o.yaw_rate_deg);
    t.Get("corner_radius", &o.corner_radius);
    t.GetEnum<HeadingMode>("heading", &o.heading, [](const std::string& h) -> std::optional<HeadingMode> {
      if (h == "path") return HeadingMode::kFollowPath;
      if (h == "hold") return HeadingMode::kHold;
      return std::nullopt;
    }, "path, hold");
    t.Get("hold_heading_deg", &o.hold_heading_deg);
    t.Get("start_heading_deg", &o.start_heading_deg);
    t.Get("mount_height", &o.mount_height);
    t.Get("mount_pitch_deg", &o.mount_pitch_deg);
    t.Get("mount_forward", &o.mount_forward);
    t.Get("trot_amplitude", &o.trot_amplitude);
    t.Get("trot_frequency", &o.trot_frequency);
    t.Get("trot_roll_deg", &o.trot_roll_deg);
    t.Get("trot_pitch_deg", &o.trot_pitch_deg);
    for (Node w : t.Items("waypoints")) o.waypoints.push_back(ReadWaypoint(w));
    t.Done();
  }
  if (top.Has("lidar")) {
    Node l = top.Child("lidar");
    LidarOptions& o = scene.lidar;
    l.Get("enabled", &o.enabled);
    l.Get("channels", &o.channels);
    l.Get("fov_deg", &o.fov_deg);
    l.Get("azimuth_step_deg", &o.azimuth_step_deg);
    l.Get("rate_hz", &o.rate_hz);
    l.Get("range_noise", &o.range_noise);
    l.Get("dropout", &o.dropout);
    l.Get("max_range", &o.max_range);
    l.Get("height", &o.height);
    l.Done();
  }
  top.Done();
  return scene;
}

}  // namespace

std::vector<Material> DefaultMaterials() {
  auto make = [](const char* name, TextureFamily f, Eigen::Vector3d color, double tile, uint32_t seed) {
    Material m;
    m.name = name;
    m.family = f;
    m.color = color;
    m.tile_m = tile;
    m.seed = seed;
    return m;
  };
  return {make("plaster", TextureFamily::kPlaster, {0.74, 0.73, 0.69}, 2.0, 11),
          make("posters", TextureFamily::kPosters, {0.70, 0.68, 0.64}, 3.0, 12),
          make("door", TextureFamily::kDoor, {0.55, 0.42, 0.30}, 2.0, 13),
          make("brick", TextureFamily::kBrick, {0.58, 0.32, 0.24}, 2.0, 14),
          make("wood", TextureFamily::kWood, {0.60, 0.45, 0.30}, 1.5, 15),
          make("noise", TextureFamily::kNoise, {0.55, 0.55, 0.55}, 1.0, 16),
          make("ceiling", TextureFamily::kCeiling, {0.85, 0.85, 0.84}, 1.2, 17),
          make("floor", TextureFamily::kFloorTiles, {0.45, 0.44, 0.42}, 1.2, 18),
          make("panelling", TextureFamily::kPanelling, {0.62, 0.47, 0.32}, 1.5, 19),
          make("speckle", TextureFamily::kSpeckle, {0.60, 0.58, 0.55}, 1.0, 20)};
}

Scene ParseScene(const std::string& text, const std::string& name) {
  Scene scene = ReadScene(ParseYaml(text, name), name);
  scene.Check();
  const SceneGeometry geometry = BuildGeometry(scene);
  CheckTrajectoryInFreeSpace(scene, geometry, Motion(scene.trajectory));
  return scene;
}

Scene LoadScene(const std::string& path) { return ParseScene(ReadFile(path), path); }

}  // namespace mhslam::synth
