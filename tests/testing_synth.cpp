#include "tests/testing_synth.h"

#include "core/file_util.h"
#include "synth/scene_io.h"
#include "synth/sequence_writer.h"

namespace mhslam::testing {

std::string RenderSmallSequence(const TempDir& tmp, int frames, bool bag, const std::string& bag_compression) {
  const std::string scene_path = std::string(MHSLAM_SOURCE_DIR) + "/scenes/marker_wall_small.yaml";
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
