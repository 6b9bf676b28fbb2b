#include "tests/testing_synth.h"

#include "core/file_util.h"
#include "synth/scene_io.h"
#include "synth/sequence_writer.h"

namespace mhslam::testing {

const char* const kRevisitCorridorScene = R"(name: revisit_corridor
materials:
  - {name: posters, family: posters, color: [0.72, 0.70, 0.66], tile_m: 3.0, seed: 31}
spaces:
  - {id: corridor, kind: corridor, min: [0, 0], max: [9, 2.4], height: 2.7, materials: {walls: posters}}
markers:
  list:
    - {id: 1, wall: corridor/north, along: 2.5, height: 1.1}
    - {id: 2, wall: corridor/south, along: 4.5, height: 1.2}
    - {id: 3, wall: corridor/north, along: 6.5, height: 1.15}
trajectory:
  speed: 0.8
  mount_height: 0.75
  mount_pitch_deg: 8
  waypoints:
    - [1.0, 1.2]
    - [6.0, 1.2]
    - {turn_deg: 180}
    - [1.5, 1.2]
    - {turn_deg: 180}
    - [5.0, 1.2]
)";

std::string RenderSmallSequence(const TempDir& tmp, int frames, bool bag, const std::string& bag_compression) {
  const std::string scene_path = mhslam::testing::SourcePath("scenes/marker_wall_small.yaml");
  const std::string text = ReadFile(scene_path);
  synth::RenderSequenceOptions o;
  o.out_dir = tmp.File("seq");
  o.frames = frames;
  o.spp = 1;
  o.bag = bag;
  o.bag_compression = bag_compression;
  o.quiet = true;
  synth::RenderSequence(synth::ParseScene(text, scene_path), text, o);
  return o.out_dir;
}

}  // namespace mhslam::testing
