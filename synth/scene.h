// The scene model of the renderer: a floor plan of axis-aligned spaces (corridors,
// rooms, landings) with walls, doors, materials, ArUco markers, the room dictionary,
// lights, the camera, the sensor model and the robot's trajectory.
//
// World frame: z up, metres. A space is the box [min.x, max.x] x [min.y, max.y] x
// [0, height]. Its four walls are named by the side they stand on:
//   south: y = min.y, normal +y    north: y = max.y, normal -y
//   west:  x = min.x, normal +x    east:  x = max.x, normal -x
// (normals point into the space, DESIGN.md). Positions along a wall ("along") are
// world coordinates along its axis: x for south/north walls, y for west/east walls.
//
// Options structs carry their defaults; Scene::Check() (called by the loader) throws
// InputError with the scene file's name and the offending item.
#pragma once

#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/calibration.h"
#include "core/pose.h"

namespace mhslam::synth {

enum class WallSide { kSouth, kNorth, kWest, kEast };
const char* WallSideName(WallSide side);
std::optional<WallSide> ParseWallSide(const std::string& name);

enum class TextureFamily { kPlaster, kPosters, kDoor, kBrick, kWood, kNoise, kCeiling, kFloorTiles, kPanelling, kSpeckle };
const char* TextureFamilyName(TextureFamily family);
std::optional<TextureFamily> ParseTextureFamily(const std::string& name);

struct Material {
  int line = 0;  // in the scene file, for messages (0: unknown)
  std::string name;
  TextureFamily family = TextureFamily::kPlaster;
  Eigen::Vector3d color{0.72, 0.71, 0.68};  // linear RGB albedo in [0, 1]
  double contrast = 1.0;    // texture amplitude multiplier, >= 0
  double tile_m = 2.0;      // metres covered by one texture tile, > 0
  uint32_t seed = 1;        // texture seed
};

struct Door {
  int line = 0;  // in the scene file, for messages (0: unknown)
  WallSide wall = WallSide::kNorth;
  double along = 0.0;   // metres: world coordinate of the door's centre along the wall axis
  double width = 0.9;   // metres
  double height = 2.05; // metres
};

struct SpaceMaterials {
  std::string walls = "plaster", floor = "floor", ceiling = "ceiling";
  std::array<std::string, 4> wall;  // per side (WallSide order), overriding `walls` when set
  const std::string& Wall(WallSide side) const {
    const std::string& w = wall[static_cast<int>(side)];
    return w.empty() ? walls : w;
  }
};

enum class SpaceKind { kCorridor, kRoom, kLanding };

struct Space {
  int line = 0;  // in the scene file, for messages (0: unknown)
  std::string id;
  SpaceKind kind = SpaceKind::kRoom;
  Eigen::Vector2d min = Eigen::Vector2d::Zero(), max = Eigen::Vector2d::Ones();  // metres
  double height = 2.6;          // metres
  SpaceMaterials materials;
  std::vector<WallSide> open;   // walls left out entirely (spaces joined without a wall)
  std::vector<Door> doors;      // openings; also cut into the coplanar wall of the neighbour
};

struct Marker {
  int line = 0;  // in the scene file, for messages (0: unknown)
  int id = 0;
  std::string wall;        // "space_id/side"
  double along = 0.0;      // metres: world coordinate of the centre along the wall axis
  double height = 1.5;     // metres above the floor (centre)
  double size = 0.17;      // metres: side of the black square (the ArUco marker size)
};

enum class RoomKind { kCorridor, kRoom };  // two labelled parallel walls / four walls

struct Room {
  int line = 0;  // in the scene file, for messages (0: unknown)
  int id = 0;
  std::string name;
  RoomKind kind = RoomKind::kCorridor;
  std::vector<std::string> walls;  // "space_id/side"
};

struct MarkerOptions {
  std::string dictionary = "DICT_APRILTAG_36h11";  // any OpenCV 4.6 predefined dictionary
  double size = 0.17;          // metres, default marker size
  double margin_cells = 2.0;   // white margin around the black border, in marker cells (>= 1.5)
};

struct Light {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // metres, world
  double intensity = 3.0;  // radiance scale: irradiance = intensity * cos / (d^2 + 0.25)
};

struct LightingOptions {
  double ambient = 0.35;           // uniform irradiance, relative units
  double fixture_spacing = 3.0;    // metres between automatic ceiling fixtures; 0 = none
  double fixture_intensity = 2.5;
  std::vector<Light> lights;       // extra lights
};

struct CameraOptions {
  CameraCalibration calibration;  // D435 colour defaults, 640x480 at 30 fps
  double exposure_s = 0.008;      // seconds, shutter open time of one row
  double readout_s = 0.0;         // seconds from the first to the last row (0: global shutter)
};

struct SensorOptions {
  bool enabled = true;        // false: an ideal linear sensor (no noise, vignetting or tone
                              // curve; the tone curve would bias edges by ~0.2 px)
  double gain = 1.0;          // scene radiance to sensor signal
  double full_well_e = 6000;  // electrons at saturation (shot noise: sqrt(signal))
  double read_noise_e = 8.0;  // electrons RMS
  double gamma = 2.2;         // tone curve exponent (display encoding)
  double vignetting = 0.25;   // relative fall-off at the image corner, [0, 1)
  bool motion_blur = true;    // integrate each ray over the exposure
  bool rolling_shutter = true;  // row-timed readout (uses CameraOptions::readout_s)
  bool grey = false;          // write 8-bit grey frames instead of colour
};

struct RenderOptions {
  int spp = 4;            // samples per pixel (stratified), 1..64
  uint32_t seed = 1;      // noise and jitter seed
  int threads = 0;        // 0: all cores
};

struct Waypoint {
  int line = 0;  // in the scene file, for messages (0: unknown)
  // Exactly one of: a position to walk to, a turn on the spot, a pause.
  std::optional<Eigen::Vector2d> xy;  // metres
  std::optional<double> turn_deg;     // degrees, + = counter-clockwise (left)
  std::optional<double> pause_s;      // seconds
  std::optional<double> speed;        // m/s for the walk to this waypoint
};

enum class HeadingMode { kFollowPath, kHold };

struct TrajectoryOptions {
  std::vector<Waypoint> waypoints;
  double speed = 0.8;             // m/s (a Spot robot walks 0.3-1.6)
  double acceleration = 0.6;      // m/s^2
  double yaw_rate_deg = 40.0;     // degrees/s, peak: turns on the spot, and corners facing along the path
  double corner_radius = 0.6;     // metres, rounding of polyline corners
  HeadingMode heading = HeadingMode::kFollowPath;
  double hold_heading_deg = 0.0;  // with kHold: yaw of the body, degrees
  double start_heading_deg = 0.0; // with kFollowPath: ignored (the first leg's direction)
  double mount_height = 0.75;     // metres, camera above the floor
  double mount_pitch_deg = 0.0;   // degrees, + looks up
  double mount_forward = 0.3;     // metres, camera ahead of the body centre
  double trot_amplitude = 0.008;  // metres, vertical body oscillation
  double trot_frequency = 2.2;    // Hz
  double trot_roll_deg = 0.4;     // degrees, roll oscillation amplitude
  double trot_pitch_deg = 0.3;    // degrees, pitch oscillation amplitude
};

struct LidarOptions {
  bool enabled = true;
  int channels = 16;
  double fov_deg = 30.0;          // vertical, symmetric (+-15)
  double azimuth_step_deg = 0.2;
  double rate_hz = 10.0;
  double range_noise = 0.03;      // metres, Gaussian sigma
  double dropout = 0.02;          // probability of a missing return
  double max_range = 60.0;        // metres
  double height = 0.9;            // metres above the floor, on the robot
};

struct Scene {
  std::string name;
  std::string source;             // file the scene was loaded from (for messages)
  std::vector<Material> materials;
  std::vector<Space> spaces;
  std::vector<Marker> markers;
  std::vector<Room> rooms;
  MarkerOptions marker_options;
  LightingOptions lighting;
  CameraOptions camera;
  SensorOptions sensor;
  RenderOptions render;
  TrajectoryOptions trajectory;
  LidarOptions lidar;
  std::map<std::string, int> lines;  // line of each top-level block in the file ("lidar": 40)
  int LineOf(const std::string& block) const {
    const auto it = lines.find(block);
    return it == lines.end() ? 0 : it->second;
  }
  double duration_s = 0.0;        // 0: the trajectory's own duration

  const Material* FindMaterial(const std::string& name) const;
  const Space* FindSpace(const std::string& id) const;
  // Semantic validation (throws InputError naming `source`).
  void Check() const;
};

// ---- Geometry derived from a scene (the truth that gt_map.yaml records) ----

// Walls are solid: a wall's surface stands this far in front of the floor plan's line,
// so that two spaces sharing a line have walls 2 x 5 cm apart (no coincident faces).
inline constexpr double kWallHalfThickness = 0.05;  // metres

struct WallGeometry {
  std::string id;                 // "space/side"
  std::string space;
  WallSide side = WallSide::kSouth;
  Eigen::Vector3d origin;         // world: the wall's start at floor level
  Eigen::Vector3d axis;           // world: unit, along the wall (increasing coordinate)
  Eigen::Vector3d normal;         // world: unit, into the space
  double length = 0.0, height = 0.0;   // metres
  double d = 0.0;                 // plane n.x + d = 0 of the wall's surface
  double plan_d = 0.0;            // the same for the floor plan's line (the surface is
                                  // kWallHalfThickness in front of it, into the space)
  bool open = false;              // no wall here
  std::vector<Eigen::Vector4d> openings;  // doors in wall coordinates: (s0, s1, z0, z1)
  const std::string* material = nullptr;
  // The solid parts as rectangles in wall coordinates (s0, s1, z0, z1).
  std::vector<Eigen::Vector4d> SolidRects() const;
  Eigen::Vector3d Point(double s, double z) const { return origin + s * axis + z * Eigen::Vector3d::UnitZ(); }
};

struct MarkerGeometry {
  int id = 0;
  double size = 0.17;
  std::string wall;
  Pose3 T_w_m;  // ArUco marker frame: x right, y up (as seen from the front), z out of the wall
  // Corners in the world, ArUco order: top-left, top-right, bottom-right, bottom-left.
  std::array<Eigen::Vector3d, 4> corners_w;
};

struct RoomGeometry {
  int id = 0;
  std::string name;
  RoomKind kind = RoomKind::kCorridor;
  std::vector<std::string> walls;
  std::vector<int> markers;
  // Paper eqs. 3 and 5 on the true planes (core/room_geometry.h), c the mean of the
  // centres of the markers on the room's walls.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
};

struct SceneGeometry {
  std::vector<WallGeometry> walls;
  std::vector<MarkerGeometry> markers;
  std::vector<RoomGeometry> rooms;
  const WallGeometry* FindWall(const std::string& id) const;
};

// Builds the walls (doors cut into coplanar neighbours), marker poses and room centres.
SceneGeometry BuildGeometry(const Scene& scene);

// The ArUco corner positions in the marker frame (z = 0), ArUco order.
std::array<Eigen::Vector3d, 4> MarkerCornersInMarker(double size);

// What surface a world point lies on, within `tolerance_m`: "marker" (a marker's square
// and about its margin: 1.5 x its size), "floor", "ceiling", "wall <material>" (the
// wall's material name), or "" (none of them: a door's reveal, a point off the surfaces).
std::string SurfaceAt(const Scene& scene, const SceneGeometry& geometry, const Eigen::Vector3d& p_w,
                      double tolerance_m = 0.02);

}  // namespace mhslam::synth
