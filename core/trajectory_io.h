// Trajectory files: TUM, EuRoC ground-truth CSV and KITTI odometry poses.
//
//  TUM    "t tx ty tz qx qy qz qw": seconds, metres, quaternion x y z w (Hamilton);
//         '#' starts a comment line. This is what evo and the TUM tools read.
//  EuRoC  "#timestamp [ns],p_x,p_y,p_z,q_w,q_x,q_y,q_z[,...]": integer nanoseconds,
//         metres, quaternion w x y z; further columns (velocities, biases) ignored.
//  KITTI  12 values a line: the 3x4 matrix [R | t] of T_w_c, row-major; no stamps
//         (poses are matched by index).
//
// Every reader rejects, with an InputError naming the file, the line and what was
// expected: a wrong number of values, a value that is not a number, NaN/inf, a zero
// quaternion, a non-orthonormal KITTI rotation, decreasing stamps, and files without
// any pose. A stamp equal to the previous one is an error under
// DuplicateStamps::kError; under kKeepFirst (the default) the later pose is dropped
// with a warning. The default exists because real reference files have such lines
// (TUM's own fr2_desk ground truth repeats 1311868229.5760), and evo accepts them: its
// nearest-stamp matching always picks the first of equal stamps.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/trajectory.h"

namespace mhslam {

enum class TrajectoryFormat { kAuto, kTum, kEuroc, kKitti };

// "auto", "tum", "euroc", "kitti" (case-sensitive); nullopt for anything else.
std::optional<TrajectoryFormat> ParseTrajectoryFormat(std::string_view name);
const char* TrajectoryFormatName(TrajectoryFormat format);

// Detects the format of `text` (named `name` in errors): ".csv" names and
// comma-separated integer-stamp lines are EuRoC, 8 values a line TUM, 12 KITTI.
TrajectoryFormat DetectTrajectoryFormat(std::string_view text, const std::string& name);

enum class DuplicateStamps { kKeepFirst, kError };

struct TrajectoryReadOptions {
  TrajectoryFormat format = TrajectoryFormat::kAuto;
  DuplicateStamps duplicates = DuplicateStamps::kKeepFirst;
};

// Parses text already in memory; `name` is used in messages. Warnings (dropped
// duplicate stamps), each naming the file and line, go to `warnings` when given.
Trajectory ParseTrajectory(std::string_view text, const std::string& name,
                           const TrajectoryReadOptions& options = {},
                           std::vector<std::string>* warnings = nullptr);
// Reads a file; kAuto detects the format from the name and the content.
Trajectory ReadTrajectory(const std::string& path, const TrajectoryReadOptions& options = {},
                          std::vector<std::string>* warnings = nullptr);

// Serialisation (exact: doubles are written in their shortest round-trip form).
std::string FormatTum(const Trajectory& trajectory);
std::string FormatEuroc(const Trajectory& trajectory);
std::string FormatKitti(const Trajectory& trajectory);
// Writes atomically (temporary + rename). TUM and EuRoC need stamps.
void WriteTrajectory(const std::string& path, const Trajectory& trajectory, TrajectoryFormat format);

}  // namespace mhslam
