// The evaluation of one SLAM run against its sequence (`mhslam eval SEQ OUT`):
// trajectory (ATE with SE(3) and Sim(3) alignment over all tracked frames and over the
// keyframes, RPE per metre, tracked ratio) and map (mapped markers; walls against the
// exact truth of gt_map.yaml and against planes PCL extracts from the LiDAR
// reference, when the run's map has walls; room centres likewise), written as
// metrics.json.
//
// The run's map is brought into the reference frame by the SE(3) ATE alignment of its
// trajectory: the SLAM claims metric scale, so no scale is taken out of the map error.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/pose.h"
#include "core/trajectory.h"
#include "eval/reference_walls.h"
#include "eval/statistics.h"
#include "eval/wall_metrics.h"

namespace mhslam::eval {

// What mhslam run's map.yaml holds that the evaluation compares: markers, walls, rooms.
//   markers: - {id, size, observations, T_w_m: {position: [x, y, z], quaternion_xyzw: [...]}}
//   walls:   - {id, plane: [nx, ny, nz, d], centre: [x, y, z], markers: [ids]}
struct SlamMapMarker {
  int id = 0;
  double size = 0.0;
  Pose3 T_w_m = Pose3::Identity();
};
//   rooms:   - {id, name, kind: two-wall|four-wall, centre: [x, y, z], anchor: [x, y, z],
//              sides: [[wall ids], [wall ids](, [..], [..])]}
struct SlamMapRoom {
  int id = 0;
  std::string name, kind;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero(), anchor = Eigen::Vector3d::Zero();
  std::vector<std::vector<std::string>> sides;  // wall ids (as in SlamMap::walls)
};
struct SlamMap {
  std::vector<SlamMapMarker> markers;
  std::vector<WallPlane> walls;
  std::vector<SlamMapRoom> rooms;
};
// Throws InputError naming the file, line and key.
SlamMap ReadSlamMap(const std::string& path);

struct MarkerError {
  int id = 0;
  double position_m = 0.0;  // centre, after the alignment
  double angle_deg = 0.0;   // full orientation difference
  double normal_deg = 0.0;  // angle between the marker planes' normals
};

// A room centre's error counts only where the walls define the centre: across the
// corridor for a two-wall room (its position along the corridor and its height follow
// the mapped markers, a convention), across both pairs for a four-wall room (not its
// height). Against the truth, the room of the same dictionary id in gt_map.yaml;
// against the LiDAR reference, the centre the extracted planes matched to the room's
// walls give for the room's own anchor.
struct RoomError {
  int id = 0;
  std::string name, kind;  // kind: the map's (two-wall | four-wall)
  double centre_m = 0.0;
};
// Against the truth, recall is over the rooms the run reached: those with two opposite
// labelled walls that each hold a marker the map has (a room can only be made from an
// opposite pair; a four-wall room from one pair is a two-wall room until the other is
// mapped); recall_labelled over every room of gt_map.yaml.
struct RoomMetrics {
  std::vector<RoomError> matched;
  size_t reference_rooms = 0, estimated_rooms = 0;
  std::optional<size_t> reached_rooms;  // the truth only
  std::optional<double> precision, recall, recall_labelled, median_centre_m, max_centre_m;
};

struct AteFigures {
  ErrorStatistics stats;
  double scale = 1.0;  // of the alignment (1 for SE(3))
};

// The map's scale along the path (ComputeScaleDrift over pairs rpe_delta_m apart).
struct ScaleDriftFigures {
  size_t pairs = 0;
  double median = 1.0, p5 = 1.0, p95 = 1.0, min = 1.0, max = 1.0;
  double worst_ratio = 1.0, worst_time_s = 0.0;  // the pair farthest from 1, its start from the reference's first stamp
};

struct RunMetricsOptions {
  // Real recordings (no rendered sequence): the reference trajectory (TUM, EuRoC or
  // KITTI; e.g. a LiDAR SLAM's) and reference cloud (PCD/PLY, the same frame) instead of
  // SEQ/groundtruth.txt and SEQ/lidar.pcd. With both given, SEQ may be empty.
  std::string reference_trajectory, reference_cloud;
  std::string sequence_name;             // the name in the tables (default: SEQ's folder, else the run's)
  double t_max_diff = 0.01;              // pose association, seconds (a 10 Hz reference needs 0.05)
  double rpe_delta_m = 1.0;              // RPE over pairs this far apart along the path
  WallMatchOptions walls;
  PlaneExtractionOptions planes;         // LiDAR reference extraction
  double lidar_wall_sample_step_m = 0.1; // samples on each extracted wall's extent (for rms_m)
};

struct RunMetrics {
  std::string sequence, mode, run_dir;
  bool complete = true;
  size_t frames = 0, tracked = 0;
  double tracked_ratio = 0.0, path_length_m = 0.0;
  std::optional<AteFigures> ate_se3, ate_sim3, ate_keyframes_se3, ate_keyframes_sim3;
  std::optional<ErrorStatistics> rpe_translation_m, rpe_rotation_deg;
  std::optional<ScaleDriftFigures> scale_drift;
  size_t gt_markers = 0;
  std::vector<MarkerError> markers;
  std::optional<ErrorStatistics> marker_position_m, marker_angle_deg;
  size_t map_walls = 0;
  std::optional<WallMetrics> walls_truth, walls_lidar;  // present when the map has walls
  size_t map_rooms = 0;
  std::optional<RoomMetrics> rooms_truth, rooms_lidar;  // present when the map has rooms
  std::vector<std::string> notes;                       // what could not be computed, and why
  Trajectory aligned_trajectory;  // the run's trajectory.txt through the ATE's SE(3) alignment (for plots)
  // S_ref_est that brings the map in (PoseAlignment: positions and orientations)
  std::optional<Sim3> map_alignment;
};

// Throws InputError when SEQ lacks groundtruth.txt (and no reference trajectory is
// given) or OUT lacks trajectory.txt / stats.json (naming the file); figures that
// cannot be computed (no tracked frame, too short for the RPE delta) are left out with
// a note.
RunMetrics EvaluateRun(const std::string& seq_dir, const std::string& run_dir, const RunMetricsOptions& options = {});

std::string FormatRunMetricsJson(const RunMetrics& m);
std::string FormatRunMetricsText(const RunMetrics& m);

// Walls of a LiDAR reference cloud as reference planes (vertical planes PCL extracts),
// with samples on a `step` grid over each wall's extent.
std::vector<WallPlane> LidarWallPlanes(const std::string& cloud_path, const PlaneExtractionOptions& options,
                                       double step);

}  // namespace mhslam::eval
