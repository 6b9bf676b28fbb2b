// Map files (`mhslam run --save-map FILE`, `--load-map FILE`): the whole SLAM map in
// one little-endian binary file, so a later run can localise in it (and extend it).
//
//   "MHSLAMMAP\0" (10 bytes), format version (uint32, kMapFormatVersion),
//   the calibration it was made with (width, height: int32; fx fy cx cy: float64),
//   keyframes (features, markers seen, point of each keypoint, covisibility, flags),
//   map points, markers, walls, rooms — each list as a uint32 count, then its items.
//
// Written atomically (temporary name, then renamed). Reading checks every count
// against the bytes left, so a corrupt or truncated file is an InputError naming the
// file, what was being read and at which byte — never a crash or a huge allocation.
#pragma once

#include <cstdint>
#include <string>

#include "core/calibration.h"
#include "slam/map.h"

namespace mhslam::slam {

constexpr uint32_t kMapFormatVersion = 1;

void SaveMap(const Map& map, const CameraCalibration& calibration, const std::string& path);

// Throws InputError for a file that is not a map, of another format version, cut short
// or corrupt, or made with another camera (image size or intrinsics differ from
// `calibration` by more than 1e-6 relative).
Map LoadMap(const std::string& path, const CameraCalibration& calibration);

}  // namespace mhslam::slam
