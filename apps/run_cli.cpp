#include "apps/run_cli.h"

#include <cstdio>
#include <memory>

#include "slam/run.h"

namespace mhslam::apps {

void AddRunCommand(CLI::App& app) {
  struct Args {
    std::string input_path, mode = "baseline", dictionary;
    double marker_size = 0.0;
    int features = 0;
    slam::RunOptions options;
    slam::InputOptions input;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "run", "run the SLAM on a recording (folder, ROS1 bag, video); writes trajectory, keyframes, map, stats");
  cmd->add_option("INPUT", a->input_path,
                  "mhslam sequence folder, TUM RGB-D folder (rgb.txt), EuRoC folder (cam0/data.csv), ROS1 .bag, or a "
                  "video file")
      ->required();
  cmd->add_option("--calib", a->input.calibration,
                  "camera.yaml (OpenCV FileStorage: image_width, image_height, camera_matrix, "
                  "distortion_coefficients, fps) instead of the input's own calibration");
  cmd->add_option("--rooms", a->input.rooms, "rooms.yaml (marker dictionary, size, rooms) instead of the input's");
  cmd->add_option("--image-topic", a->input.image_topic, "bags: the image topic (default: the only one)");
  cmd->add_option("--info-topic", a->input.info_topic, "bags: the CameraInfo topic (default: the first one)");
  cmd->add_option("--fps", a->input.fps, "videos: stamps = frame index / fps instead of the container's");
  cmd->add_option("-o,--output", a->options.out_dir, "output folder")->required();
  cmd->add_option("--mode", a->mode, "baseline (UcoSLAM-style) or semantic (walls and rooms)")->capture_default_str();
  cmd->add_option("--frames", a->options.max_frames, "process at most this many frames");
  cmd->add_option("--dictionary", a->dictionary, "ArUco dictionary (default: rooms.yaml's, else DICT_APRILTAG_36h11)");
  cmd->add_option("--marker-size", a->marker_size, "marker side, metres (default: rooms.yaml's, else 0.17)");
  cmd->add_option("--features", a->features, "ORB features per frame (default 2000)");
  cmd->add_flag("--marker-edges", [a](int64_t) { a->options.slam.markers.edge_refinement = true; },
               "marker corners from the black border's fitted sides after cornerSubPix (unbiased; experimental)");
  cmd->add_option("--marker-gamma", a->options.slam.markers.gamma,
                  "with --marker-edges: the camera's tone curve exponent, undone where the sides are fitted (1: a "
                  "linear camera)")
      ->capture_default_str();
  cmd->add_flag("--no-markers", [a](int64_t) { a->options.use_markers = false; },
               "keypoints only: ignore the markers (two-view start, arbitrary scale)");
  cmd->add_flag("--no-global-ba", [a](int64_t) { a->options.slam.global_ba = false; },
               "no final optimisation of the whole map (trajectory.txt from the local adjustments)");
  cmd->add_option("--save-map", a->options.save_map, "write the final map to this file (binary, versioned)");
  cmd->add_flag("--record-matches", a->options.record_matches,
                "write matches.txt: each tracked frame's keypoint matches to map points, for `mhslam eval matches`");
  cmd->add_option("--load-map", a->options.load_map,
                  "start from a map saved with --save-map: localise in it (same camera) and extend it");
  cmd->add_flag("--loops", [a](int64_t) { a->options.slam.loop_closing = true; },
               "loop closure: pose graph + global BA when an old marker or place (bag of words) is seen again (experimental)");
  cmd->add_flag("--no-keypoint-loops", [a](int64_t) { a->options.slam.keypoint_loops = false; },
               "with --loops: marker loops only, no bag-of-words loop detection");
  cmd->add_flag("--no-marker-loops", [a](int64_t) { a->options.slam.marker_loops = false; },
               "with --loops: keypoint (bag-of-words) loops only");
  cmd->add_flag("--bridge", [a](int64_t) { a->options.slam.bridge = true; },
               "lost 3 s in unmapped space: re-start tracking in the same map at the extrapolated pose (experimental)");
  cmd->add_option("--bridge-after", a->options.slam.bridge_after_s,
                  "with --bridge, seconds lost in unmapped space before tracking re-starts")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_flag("--no-bridge-marker-scale", [a](int64_t) { a->options.slam.bridge_marker_scale = false; },
               "with --bridge, keep a two-view segment at the scale of the speed it was re-started with (ablation)");
  cmd->add_flag("--ambiguous-markers", [a](int64_t) { a->options.slam.ambiguous_marker_max_points = 50; },
               "where keyframes hold fewer than 50 map points (a blank wall), map a head-on, ambiguous marker on its "
               "better IPPE solution after two keyframes (experimental)");
  cmd->add_flag("--no-marker-views-init", [a](int64_t) { a->options.slam.marker_views_init = false; },
               "do not start the map from two views of ambiguous markers (ablation)");
  cmd->add_flag("--no-frame-to-frame", [a](int64_t) { a->options.slam.frame_to_frame = false; },
               "no frame-to-frame tracking where the map does not reach the view (ablation)");
  cmd->add_flag("--no-coast", [a](int64_t) { a->options.slam.coast = false; },
               "do not keep a frame nothing tracks after a marker-only one at the motion model's prediction for the "
               "next (ablation)");
  cmd->add_option("--pose-floor-accel", a->options.slam.pose_floor_accel,
                  "hold the directions a tracked pose's points leave free (a turn seen on a sliver of the image) to the "
                  "motion model's prediction, trusted to this angular acceleration, rad/s^2 (0: off; experimental)")
      ->capture_default_str();
  cmd->add_option("--reloc-probation", a->options.slam.reloc_probation_s,
                  "seconds a relocalisation from keypoints alone stays on probation (markers it sees first not mapped yet) "
                  "unless a mapped marker is tracked; one that a marker contradicts is undone (0: off, and no candidate "
                  "pose is checked against the markers)")
      ->capture_default_str();
  cmd->add_flag("--rolling-shutter", [a](int64_t) { a->options.slam.rolling_shutter = true; },
               "compensate the rolling shutter (camera.yaml's rolling_shutter_line_s) at the turn rate");
  cmd->add_flag("--rolling-shutter-flow", [a](int64_t) { a->options.slam.rolling_shutter_flow = true; },
                "compensate the rolling shutter by each keypoint's image motion from the previous frame (experimental)");
  cmd->add_option("--marker-hold-points", a->options.slam.ba.marker_hold_min_points,
                  "a local adjustment whose new keyframe holds fewer map points than this keeps the markers where they "
                  "are (0: off; experimental)")
      ->capture_default_str();
  cmd->add_option("--keyframe-marker-max-turn", a->options.slam.keyframe_marker_max_turn_deg,
                  "a new keyframe leaves out the view of a mapped marker seen turned more than this against the map, "
                  "degrees (0: off; experimental)")
      ->capture_default_str();
  cmd->add_flag("--carry-weak-keyframes", [a](int64_t) { a->options.slam.ba.carry_weak_keyframes = true; },
               "whole-map optimisations leave keyframes with few observations out and carry them along with their "
               "neighbours instead of holding them fixed (experimental)");
  cmd->add_flag("--marker-centres", [a](int64_t) { a->options.slam.ba.marker_centres = true; },
               "the bundle adjustments also use the centres of markers not mapped yet, at the distance their size "
               "gives (experimental)");
  cmd->add_flag("--no-backtrack", [a](int64_t) { a->options.slam.backtrack = false; },
               "do not track the frames lost before a resumption backwards from it (ablation)");
  cmd->add_flag("--no-semantic-loops", [a](int64_t) { a->options.slam.semantic_loops = false; },
               "semantic mode: no whole-map optimisation when a wall or room is re-visited (ablation)");
  cmd->add_flag("--no-rooms", [a](int64_t) { a->options.slam.room_layer.enabled = false; },
               "semantic mode: walls only, no room nodes (ablation)");
  cmd->add_flag("--no-room-structure", [a](int64_t) { a->options.slam.room_layer.structure = false; },
               "semantic mode: room nodes without the parallel/perpendicular wall factors (ablation)");
  cmd->add_option("--room-structure-sigma", a->options.slam.room_layer.sigma_structure_deg,
                  "semantic mode: sigma of the parallel/perpendicular wall factors, degrees")
      ->capture_default_str();
  cmd->add_option("--single-view-min-side", a->options.slam.single_view_min_side_px,
                  "a marker's pose from one unambiguous view only when it is at least this large, pixels (0: any)")
      ->capture_default_str();
  cmd->add_flag("--point-plane", [a](int64_t) { a->options.slam.walls.point_on_wall = true; },
               "semantic mode: also tie the map points on a wall to its plane (point-on-wall factors; ablation)");
  cmd->add_flag("--quiet,-q", a->options.quiet, "no progress line");
  cmd->callback([a] {
    a->options.mode = slam::ParseSlamMode(a->mode);
    auto source = slam::OpenInput(a->input_path, a->input);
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
                 "markers, %zu walls, %zu rooms, %zu loops (%zu corrected); %.1f s (%.1f frames/s) -> %s\n",
                 s.frames, s.skipped, s.tracked, 100.0 * s.TrackedRatio(), s.lost, s.keyframes, s.points, s.markers,
                 s.walls, s.rooms, s.loops, s.loops_applied, s.seconds, s.fps, a->options.out_dir.c_str());
  });
}

}  // namespace mhslam::apps
