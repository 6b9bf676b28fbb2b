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
# No gate on the mean over all scenes at this commit: seq04's two modes track different
# shares of the sequence (the baseline is lost at the first door for good, 29 %; the
# semantic run relocalises 12 m short on the look-alike corridor, 65 %), and an RMSE over
# different frames is no comparison; its 5.6 m would carry any mean (+287 % of 1.82 m).
# The per-scene semantic-vs-baseline bounds below hold on the other seven.
scenes:
  # Figures at the commit that set these bounds (SE(3) ATE RMSE, tracked share, semantic
  # against the baseline) in the comment above each scene.
  # 0.136 m 89.5 % | semantic 0.131 m (-4 %), walls 2.3 deg / 5.7 cm
  - name: marker_wall_small
    fps: 15
    gates:
      baseline: {ate_rmse_m: 0.25, tracked_min: 0.85}
      semantic: {ate_rmse_m: 0.22, tracked_min: 0.85, vs_baseline: 0.05, wall_angle_median_deg: 3.0,
                 wall_offset_median_m: 0.08}
  # 0.107 m 85.6 % | semantic 0.083 m (-23 %), 3 walls 1.8 deg / 3.2 cm, the corridor's
  # centre 0.7 cm | walls only 0.095 m | the paper's factors only 0.095 m | + point-on-wall
  # 0.057 m, walls 1.2 deg / 4.8 cm
  - name: corridor_small
    fps: 15
    variants: [baseline, semantic, walls, rooms_eqs, point_plane]
    gates:
      baseline: {ate_rmse_m: 0.20, tracked_min: 0.75}
      semantic: {ate_rmse_m: 0.20, tracked_min: 0.75, vs_baseline: 0.12, wall_angle_median_deg: 3.0,
                 wall_offset_median_m: 0.05, wall_recall_min: 0.375, wall_precision_min: 1.0,
                 room_recall_min: 1.0, room_centre_median_m: 0.05}
      walls: {ate_rmse_m: 0.17, wall_recall_min: 0.375, wall_precision_min: 1.0}
      rooms_eqs: {ate_rmse_m: 0.17, room_recall_min: 1.0, room_centre_median_m: 0.05}
      point_plane: {ate_rmse_m: 0.17, wall_angle_median_deg: 2.5, wall_offset_median_m: 0.07,
                    wall_recall_min: 0.375, wall_precision_min: 1.0}
  # 0.163 m 91.7 % | semantic 0.153 m (-7 %), 3 of 10 walls, 1 of 2 rooms
  - name: seq01
    fps: 15
    end: 40
    gates:
      baseline: {ate_rmse_m: 0.36, tracked_min: 0.85}
      semantic: {ate_rmse_m: 0.30, tracked_min: 0.85, vs_baseline: 0.0, wall_recall_min: 0.2, room_recall_min: 0.5}
  # 0.080 m 77.7 % | semantic 0.078 m (-2 %), 1 of 2 rooms
  - name: seq02
    fps: 15
    end: 40
    gates:
      baseline: {ate_rmse_m: 0.20, tracked_min: 0.70}
      semantic: {ate_rmse_m: 0.17, tracked_min: 0.70, vs_baseline: 0.10, room_recall_min: 0.5}
  # 0.336 m 38.3 % (lost in the first room) | semantic 0.372 m (+11 %)
  - name: seq03
    fps: 15
    end: 40
    gates:
      baseline: {ate_rmse_m: 1.0, tracked_min: 0.3}
      semantic: {ate_rmse_m: 1.0, tracked_min: 0.3, vs_baseline: 0.25}
  # 0.470 m 29.0 % (lost at the first door for good) | semantic 5.64 m 64.7 % (relocalised
  # 12 m short on the look-alike corridor after 22 s lost), 1 of 2 rooms, centre 4 cm |
  # walls only 5.63 m | the paper's factors only 5.63 m. No semantic-vs-baseline bound:
  # see the top.
  - name: seq04
    fps: 15
    variants: [baseline, semantic, walls, rooms_eqs]
    gates:
      baseline: {ate_rmse_m: 1.0, tracked_min: 0.25}
      semantic: {ate_rmse_m: 8.0, tracked_min: 0.25, room_recall_min: 0.5, room_centre_median_m: 0.15}
      walls: {ate_rmse_m: 8.0, tracked_min: 0.25}
      rooms_eqs: {ate_rmse_m: 8.0, tracked_min: 0.25, room_recall_min: 0.5, room_centre_median_m: 0.15}
  # 0.075 m 48.4 % (lost at 12 s facing a wall close up, at the end of the first aisle) |
  # semantic 0.073 m (-2 %)
  - name: seq05
    fps: 15
    end: 40
    gates:
      baseline: {ate_rmse_m: 0.15, tracked_min: 0.40}
      semantic: {ate_rmse_m: 0.15, tracked_min: 0.40, vs_baseline: 0.15}
  # 0.451 m 38.6 % (lost at 19 s, the first corner) | semantic 0.502 m (+11 %)
  - name: seq06
    fps: 15
    end: 40
    gates:
      baseline: {ate_rmse_m: 0.8, tracked_min: 0.30}
      semantic: {ate_rmse_m: 0.8, tracked_min: 0.30, vs_baseline: 0.25}
