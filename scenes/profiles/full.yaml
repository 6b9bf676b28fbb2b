# The suite's `full` profile: the six paper-analog scenes at full length, at the
# camera's 30 frames/s and the scenes' own samples a pixel, three sensor-noise seeds,
# every variant. Its gates are the accuracy targets the project states (issues 5 and
# 6): semantic mode within 2 % of the baseline everywhere and 25 % better on seq04,
# walls within 1 deg / 3 cm of the truth, room centres within 10 cm, every labelled
# wall and room found and none invented, ATE within 0.5 % of the path where markers
# are revisited. About 72 000 frames to render and 290 000 to track: hours on a
# 2-core machine, so run it scaled out (--emit-jobs; README).
profile: full
description: >-
  The six paper-analog scenes at full length, 30 frames/s, the scenes' samples a pixel,
  seeds 1-3, baseline, semantic and the ablations.
seeds: 3
spp: 4
variants:
  baseline: {run: [--mode, baseline], about: "UcoSLAM-style ORB + marker SLAM"}
  semantic: {run: [--mode, semantic], about: "walls and rooms (marker-to-wall, wall-to-room and room-structure factors)"}
  walls: {run: [--mode, semantic, --no-rooms], about: "walls only, no room nodes"}
  rooms_eqs: {run: [--mode, semantic, --no-room-structure], about: "walls and rooms with the paper's factors only (no parallel/perpendicular walls)"}
  point_plane: {run: [--mode, semantic, --point-plane], about: "walls and rooms plus point-on-wall factors for the map points on the walls"}
  # not run by default: `--variants ... loops semantic_loops --every-scene` (README, loop closure),
  # and the semantic mode without its semantic loop closure (on by default since it measured better)
  no_semantic_loops: {run: [--mode, semantic, --no-semantic-loops], about: "semantic without the whole-map optimisation at a re-visited wall or room"}
  loops: {run: [--mode, baseline, --loops], about: "baseline with marker and keypoint loop closure"}
  semantic_loops: {run: [--mode, semantic, --loops], about: "semantic with marker and keypoint loop closure"}
default_variants: [baseline, semantic, walls, rooms_eqs, point_plane]
overall_gates:                   # lower on the mean of the six (issue 6)
  semantic: {vs_baseline: 0.0}
scenes:
  - name: seq01
    gates:
      baseline: {tracked_min: 0.95}
      semantic: &semantic_targets
        vs_baseline: 0.02
        tracked_min: 0.95
        wall_angle_median_deg: 1.0
        wall_offset_median_m: 0.03
        wall_labelled_recall_min: 1.0
        wall_precision_min: 1.0
        room_centre_median_m: 0.10
        room_labelled_recall_min: 1.0
        room_precision_min: 1.0
  - name: seq02
    gates:
      baseline: {tracked_min: 0.95}
      semantic: *semantic_targets
  - name: seq03
    gates:
      baseline: {tracked_min: 0.95}
      semantic: *semantic_targets
  - name: seq04
    gates:
      baseline: {tracked_min: 0.95}
      semantic:
        vs_baseline: -0.25
        tracked_min: 0.95
        wall_angle_median_deg: 1.0
        wall_offset_median_m: 0.03
        wall_labelled_recall_min: 1.0
        wall_precision_min: 1.0
        room_centre_median_m: 0.10
        room_labelled_recall_min: 1.0
        room_precision_min: 1.0
  - name: seq05
    gates:
      baseline: {tracked_min: 0.95}
      semantic: *semantic_targets
  - name: seq06
    gates:
      baseline: {tracked_min: 0.95, ate_path_percent: 0.5}
      semantic:
        vs_baseline: 0.02
        tracked_min: 0.95
        ate_path_percent: 0.5
        wall_angle_median_deg: 1.0
        wall_offset_median_m: 0.03
        room_centre_median_m: 0.10
