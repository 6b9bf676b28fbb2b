#include "apps/render_cli.h"

#include <iostream>
#include <memory>

#include "core/file_util.h"
#include "synth/scene_io.h"
#include "synth/sequence_writer.h"

namespace mhslam::apps {

void AddRenderCommand(CLI::App& app) {
  struct Args {
    std::string scene;
    synth::RenderSequenceOptions options;
    int frames = 0, spp = 0;
    double fps = 0, end = -1;
    long seed = -1;
    bool grey = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("render", "render a scene into a sequence folder with exact ground truth");
  cmd->add_option("SCENE", a->scene, "scene file (scenes/*.yaml)")->required();
  cmd->add_option("-o,--output", a->options.out_dir, "output sequence folder")->required();
  cmd->add_option("--frames", a->frames, "at most this many frames")->check(CLI::PositiveNumber);
  cmd->add_option("--fps", a->fps, "frames per second (default: the scene camera's)")->check(CLI::Range(0.1, 1000.0));
  cmd->add_option("--seed", a->seed, "noise seed (default: the scene's)")->check(CLI::Range(0L, 4294967295L));
  cmd->add_option("--spp", a->spp, "samples per pixel (default: the scene's)")->check(CLI::Range(1, 64));
  cmd->add_option("--start", a->options.start_s, "first frame time, seconds")->check(CLI::NonNegativeNumber);
  cmd->add_option("--end", a->end, "last frame time, seconds (default: the trajectory's end)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--png-level", a->options.png_level, "zlib level of the PNG frames (0-9)")
      ->check(CLI::Range(0, 9))
      ->capture_default_str();
  cmd->add_flag("--force", a->options.force, "render even if the folder is up to date");
  cmd->add_flag("--bag", a->options.bag, "also write the frames as a ROS1 bag (sequence.bag, D435 topics)");
  cmd->add_option("--bag-compression", a->options.bag_compression, "the bag's chunks: none, bz2, lz4 (implies --bag)")
      ->check(CLI::IsMember({"none", "bz2", "lz4"}))
      ->capture_default_str();
  cmd->add_flag("--grey", a->grey, "write 8-bit grey frames (faster to encode; what the SLAM reads)");
  cmd->add_flag("--quiet,-q", a->options.quiet, "no progress line");
  cmd->callback([a] {
    const std::string text = ReadFile(a->scene);
    synth::Scene scene = synth::ParseScene(text, a->scene);
    if (a->grey) scene.sensor.grey = true;
    if (a->options.bag_compression != "none") a->options.bag = true;
    if (a->frames > 0) a->options.frames = a->frames;
    if (a->spp > 0) a->options.spp = a->spp;
    if (a->fps > 0) a->options.fps = a->fps;
    if (a->seed >= 0) a->options.seed = static_cast<uint32_t>(a->seed);
    if (a->end >= 0) a->options.end_s = a->end;
    const synth::RenderSummary s = synth::RenderSequence(scene, text, a->options);
    if (s.reused) {
      std::cerr << "render: " << a->options.out_dir << " is up to date (" << s.frames << " frames), reused\n";
      return;
    }
    std::fprintf(stderr,
                 "render: %d frames in %.1f s into %s (renderer %.1f frames/s, %.1f Mrays/s; thread time: trace %.1f s, "
                 "shade %.1f s, sensor %.1f s, PNG %.1f s)\n",
                 s.frames, s.seconds, a->options.out_dir.c_str(), s.render_fps, s.mrays_per_s, s.trace_s, s.shade_s,
                 s.sensor_s, s.encode_s);
  });
}

}  // namespace mhslam::apps
