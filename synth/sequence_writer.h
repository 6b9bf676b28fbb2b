// `mhslam render`: renders a scene into the sequence folder of DESIGN.md
//   camera.yaml, rooms.yaml, images/NNNNNN.png, images.txt, groundtruth.txt,
//   gt_map.yaml, render.json
// The folder is written as "<dir>.tmp.<pid>" and renamed into place at the end, so a
// folder that looks complete is complete; an interrupted render leaves only the
// temporary folder (with the frames it finished). A folder whose render.json has the
// same key (scene text, overrides, renderer version) is reused, not re-rendered.
#pragma once

#include <optional>
#include <string>

#include "synth/scene.h"

namespace mhslam::synth {

inline constexpr const char* kRendererVersion = "mhslam-synth-2";
// Written stamps are the trajectory's clock plus this epoch (2023-11-14), as a real
// recording's are: it keeps every stamp positive (ROS forbids time 0) and exercises
// the precision of 1e9-second stamps in every reader.
inline constexpr double kStampEpoch = 1700000000.0;  // seconds

struct RenderSequenceOptions {
  std::string out_dir;
  std::optional<int> frames;       // at most this many frames
  std::optional<double> fps;       // frames per second (default: the camera's)
  std::optional<uint32_t> seed;    // noise seed (default: the scene's)
  std::optional<int> spp;          // samples per pixel
  double start_s = 0.0;            // seconds on the trajectory's clock
  std::optional<double> end_s;     // default: the trajectory's end (or duration_s)
  int png_level = 1;               // zlib level of the PNG frames
  bool quiet = false;
  bool force = false;              // re-render even if the folder is up to date
  bool bag = false;                // also write sequence.bag (ROS1)
  std::string bag_compression = "none";  // its chunks': none, bz2, lz4
};

struct RenderSummary {
  int frames = 0;
  bool reused = false;
  double seconds = 0.0;            // wall time
  double render_fps = 0.0;         // frames/s of the renderer alone
  double trace_s = 0.0, shade_s = 0.0, sensor_s = 0.0, encode_s = 0.0;  // summed over threads
  double mrays_per_s = 0.0;
};

// `scene_text` is the scene file's content (hashed into the reuse key).
RenderSummary RenderSequence(const Scene& scene, const std::string& scene_text, const RenderSequenceOptions& options);

// The hash of a scene file's text that render.json records (scene_hash).
std::string SceneTextHash(const std::string& scene_text);

// The scene a sequence folder was rendered from: render.json's scene_file, checked
// against its scene_hash. InputError naming the file when render.json is missing or
// malformed, or the scene file is gone or has changed since.
Scene LoadRenderedScene(const std::string& sequence_dir);

// Text of rooms.yaml and gt_map.yaml (exposed for tests).
std::string FormatRoomsYaml(const Scene& scene, const SceneGeometry& geometry);
std::string FormatGtMapYaml(const SceneGeometry& geometry);

}  // namespace mhslam::synth
