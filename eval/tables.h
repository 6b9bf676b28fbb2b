// Tables over evaluated runs (metrics.json of `mhslam eval SEQ OUT`), in the form of
// the paper's Table II: one row per sequence, per mode the SE(3) ATE RMSE and STD in
// metres, the lower RMSE of a row in bold. Several runs of one (sequence, mode) — seeds
// — are shown as mean ± standard deviation over the runs.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace mhslam::eval {

struct RunRow {
  std::string sequence, mode, source;  // source: the metrics.json it came from
  std::optional<double> rmse, std;     // SE(3) ATE, metres; absent when nothing was tracked
  double tracked_ratio = 0.0;
};

// Reads metrics.json (or a run folder holding one); InputError names the file and key.
RunRow ReadRunRow(const std::string& path);

enum class TableFormat { kMarkdown, kCsv, kLatex };
std::optional<TableFormat> ParseTableFormat(const std::string& name);  // md | csv | tex

// Modes in the order baseline, semantic, then the others alphabetically.
std::string FormatAteTable(const std::vector<RunRow>& rows, TableFormat format);

// The map's figures of one run (metrics.json: walls and rooms against gt_map.yaml and
// against the LiDAR reference); absent where the run could not measure them.
struct MapRow {
  std::string sequence, mode, source;
  std::optional<double> walls_mapped, wall_matched, wall_truth, wall_reached, wall_precision, wall_recall, wall_angle_deg,
      wall_offset_m, lidar_matched, lidar_walls, lidar_angle_deg, lidar_offset_m, lidar_rms_m;
  std::optional<double> rooms_mapped, room_matched, room_truth, room_reached, room_precision, room_recall, room_centre_m,
      room_lidar_centre_m;
};
MapRow ReadMapRow(const std::string& path);  // metrics.json or a run folder; InputError names the file

// One row per (sequence, mode) that mapped walls (rooms): counts, precision, recall,
// median errors; several runs of one (sequence, mode) are averaged.
std::string FormatWallTable(const std::vector<MapRow>& rows, TableFormat format);
std::string FormatRoomTable(const std::vector<MapRow>& rows, TableFormat format);

}  // namespace mhslam::eval
