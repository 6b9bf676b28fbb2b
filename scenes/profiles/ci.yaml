# The suite's `ci` profile: every paper-analog scene in a reduced form plus the small
# scenes, at 15 frames/s and 1 sample a pixel, one seed; under 15 minutes on 2 cores.
# CI runs it through scripts/test.sh; the gates below are regression bounds: the
# figures of the commit that set them, with room for the run-to-run change an
# unrelated edit of the SLAM can cause (a single run's trajectory is chaotic in where
# tracking is lost and how it resumes). The paper's accuracy targets are the full
# profile's (scenes/profiles/full.yaml).
profile: ci
description: >-
  Reduced forms of the six paper-analog scenes (the first 40 s; seq04 whole, for its
  two doors) and the two small scenes, 15 frames/s, 1 sample a pixel, seed 1.
seeds: 1
spp: 1
variants:
  baseline: {run: [--mode, baseline], about: "UcoSLAM-style ORB + marker SLAM"}
  semantic: {run: [--mode, semantic], about: "walls and rooms (marker-to-wall, wall-to-room and room-structure factors)"}
  walls: {run: [--mode, semantic, --no-rooms], about: "walls only, no room nodes"}
  rooms_eqs: {run: [--mode, semantic, --no-room-structure], about: "walls and rooms with the paper's factors only (no parallel/perpendicular walls)"}
  point_plane: {run: [--mode, semantic, --point-plane], about: "walls and rooms plus point-on-wall factors for the map points on the walls"}
default_variants: [baseline, semantic]
# The mean RMSE of the semantic runs over the baseline's, all scenes: -1.8 % at the
# commit that set it (seq03 and seq04 weigh most).
overall_gates:
  semantic: {vs_baseline: 0.05}
scenes:
  # Figures at the commit that set these bounds (SE(3) ATE RMSE, tracked share, semantic
  # against the baseline) in the comment above each scene.
  # 0.132 m 96.7 % | semantic 0.111 m (-16 %), walls 1.4 deg / 2.9 cm
  - name: marker_wall_small
    fps: 15
    gates:
      baseline: {ate_rmse_m: 0.25, tracked_min: 0.9}
      semantic: {ate_rmse_m: 0.22, tracked_min: 0.9, vs_baseline: 0.0, wall_angle_median_deg: 2.5,
                 wall_offset_median_m: 0.05}
  # 0.106 m 80.9 % | semantic 0.103 m (-3 %), 3 walls 1.4 deg / 3.3 cm, the corridor's
  # centre 2.6 cm | walls only 0.079 m | the paper's factors only 0.079 m | + point-on-wall
  # 0.087 m, walls 1.1 deg / 1.8 cm
  - name: corridor_small
    fps: 15
    variants: [baseline, semantic, walls, rooms_eqs, point_plane]
    gates:
      baseline: {ate_rmse_m: 0.20, tracked_min: 0.7}
      semantic: {ate_rmse_m: 0.20, tracked_min: 0.7, vs_baseline: 0.12, wall_angle_median_deg: 3.0,
                 wall_offset_median_m: 0.05, wall_recall_min: 0.375, wall_precision_min: 1.0,
                 room_recall_min: 1.0, room_centre_median_m: 0.05}
      walls: {ate_rmse_m: 0.15, wall_recall_min: 0.375, wall_precision_min: 1.0}
      rooms_eqs: {ate_rmse_m: 0.15, room_recall_min: 1.0, room_centre_median_m: 0.05}
      point_plane: {ate_rmse_m: 0.17, wall_angle_median_deg: 2.5, wall_offset_median_m: 0.04,
                    wall_recall_min: 0.375, wall_precision_min: 1.0}
  # 0.212 m 98.8 % | semantic 0.176 m (-17 %), 1 of 2 rooms
  - name: seq01
    fps: 15
    end: 40
    gates:
      baseline: {ate_rmse_m: 0.36, tracked_min: 0.9}
      semantic: {ate_rmse_m: 0.30, tracked_min: 0.9, vs_baseline: -0.02, wall_recall_min: 0.2, room_recall_min: 0.5}
  # 0.134 m 84.4 % | semantic 0.097 m (-28 %), 1 of 2 rooms
  - name: seq02
    fps: 15
    end: 40
    gates:
      baseline: {ate_rmse_m: 0.23, tracked_min: 0.75}
      semantic: {ate_rmse_m: 0.17, tracked_min: 0.75, vs_baseline: -0.13, room_recall_min: 0.5}
  # 2.25 m 24.6 % (lost in the first room) | semantic 2.23 m (-1 %)
  - name: seq03
    fps: 15
    end: 40
    gates:
      baseline: {ate_rmse_m: 3.4, tracked_min: 0.2}
      semantic: {ate_rmse_m: 3.4, tracked_min: 0.2, vs_baseline: 0.14}
  # 5.61 m 65.3 % (lost 21 s at the wood wall) | semantic 5.59 m (0 %), 1 of 2 rooms,
  # centre 7.5 cm | walls only 5.60 m | the paper's factors only 5.60 m
  - name: seq04
    fps: 15
    variants: [baseline, semantic, walls, rooms_eqs]
    gates:
      baseline: {ate_rmse_m: 8.0, tracked_min: 0.55}
      semantic: {ate_rmse_m: 8.0, tracked_min: 0.55, vs_baseline: 0.15, room_recall_min: 0.5,
                 room_centre_median_m: 0.15}
      walls: {ate_rmse_m: 8.0, tracked_min: 0.55}
      rooms_eqs: {ate_rmse_m: 8.0, tracked_min: 0.55, room_recall_min: 0.5, room_centre_median_m: 0.15}
  # 0.035 m 24.1 % (lost at 12 s facing a wall close up) | semantic the same (no wall
  # forms before the track is lost)
  - name: seq05
    fps: 15
    end: 40
    gates:
      baseline: {ate_rmse_m: 0.10, tracked_min: 0.15}
      semantic: {ate_rmse_m: 0.10, tracked_min: 0.15, vs_baseline: 0.15}
  # 0.068 m 41.9 % (lost at 19 s, the first corner) | semantic 0.043 m (-37 %)
  - name: seq06
    fps: 15
    end: 40
    gates:
      baseline: {ate_rmse_m: 0.12, tracked_min: 0.33}
      semantic: {ate_rmse_m: 0.10, tracked_min: 0.33, vs_baseline: -0.22}
