#include "apps/run_cli.h"

#include <cstdio>
#include <memory>

#include "slam/run.h"

namespace mhslam::apps {

void AddRunCommand(CLI::App& app) {
  struct Args {
    std::string input, mode = "baseline", dictionary;
    double marker_size = 0.0;
    int features = 0;
    slam::RunOptions options;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("run", "run the SLAM on a sequence folder; writes trajectory, keyframes, map, stats");
  cmd->add_option("INPUT", a->input, "sequence folder (camera.yaml, images.txt, optional rooms.yaml)")->required();
  cmd->add_option("-o,--output", a->options.out_dir, "output folder")->required();
  cmd->add_option("--mode", a->mode, "baseline (UcoSLAM-style) or semantic (walls and rooms)")->capture_default_str();
  cmd->add_option("--frames", a->options.max_frames, "process at most this many frames");
  cmd->add_option("--dictionary", a->dictionary, "ArUco dictionary (default: rooms.yaml's, else DICT_APRILTAG_36h11)");
  cmd->add_option("--marker-size", a->marker_size, "marker side, metres (default: rooms.yaml's, else 0.17)");
  cmd->add_option("--features", a->features, "ORB features per frame (default 2000)");
  cmd->add_flag("--no-markers", [a](int64_t) { a->options.use_markers = false; },
               "keypoints only: ignore the markers (two-view start, arbitrary scale)");
  cmd->add_flag("--quiet,-q", a->options.quiet, "no progress line");
  cmd->callback([a] {
    a->options.mode = slam::ParseSlamMode(a->mode);
    auto source = slam::OpenSequenceFolder(a->input);
    // Marker dictionary and size: flags, else the room dictionary, else the defaults.
    slam::SlamOptions& so = a->options.slam;
    if (const auto& rooms = source->rooms()) {
      so.markers.dictionary = rooms->dictionary;
      so.markers.marker_size = rooms->marker_size;
    }
    if (!a->dictionary.empty()) so.markers.dictionary = a->dictionary;
    if (a->marker_size != 0.0) so.markers.marker_size = a->marker_size;
    if (a->features > 0) so.orb.features = a->features;
    const slam::RunSummary s = slam::RunSlam(source.get(), a->options);
    std::fprintf(stderr,
                 "run: %zu frames (%zu skipped), %zu tracked (%.1f %%), %zu lost; %zu keyframes, %zu points, %zu "
                 "markers; %.1f s (%.1f frames/s) -> %s\n",
                 s.frames, s.skipped, s.tracked, 100.0 * s.TrackedRatio(), s.lost, s.keyframes, s.points, s.markers,
                 s.seconds, s.fps, a->options.out_dir.c_str());
  });
}

}  // namespace mhslam::apps
