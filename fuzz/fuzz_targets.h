// The parsers mhslam points at files from anyone, as fuzz entry points: each takes the
// bytes of one input, returns normally when the input is read or rejected with a
// named InputError, and lets anything else escape (a crash, a LogicError, a sanitizer
// report): those are bugs. Built into the libFuzzer targets (scripts/fuzz.sh) and into
// the regression test that replays tests/fuzz_regressions/ in CI.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace mhslam::fuzz {

using Target = void (*)(const uint8_t* data, size_t size);

void Trajectory(const uint8_t* data, size_t size);      // TUM / EuRoC / KITTI (each format, and auto)
void Calibration(const uint8_t* data, size_t size);     // camera.yaml (OpenCV FileStorage)
void RoomDictionary(const uint8_t* data, size_t size);  // rooms.yaml or the vS-Graphs JSON
void Scene(const uint8_t* data, size_t size);           // scenes/*.yaml
void Profile(const uint8_t* data, size_t size);         // scenes/profiles/*.yaml
void MapFile(const uint8_t* data, size_t size);         // --load-map files
void MapPly(const uint8_t* data, size_t size);          // map.ply of a run (mhslam view)
void Bag(const uint8_t* data, size_t size);             // ROS1 bags (opening and reading)
void Matches(const uint8_t* data, size_t size);         // matches.txt of a run (mhslam eval matches)

struct NamedTarget {
  const char* name;
  Target run;
};
const std::vector<NamedTarget>& Targets();

}  // namespace mhslam::fuzz
