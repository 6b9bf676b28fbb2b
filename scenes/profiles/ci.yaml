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
  two doors) and the three small scenes, 15 frames/s, 1 sample a pixel, seed 1.
seeds: 1
spp: 1
variants:
  baseline: {run: [--mode, baseline], about: "UcoSLAM-style ORB + marker SLAM"}
  semantic: {run: [--mode, semantic], about: "walls and rooms (marker-to-wall, wall-to-room and room-structure factors)"}
  walls: {run: [--mode, semantic, --no-rooms], about: "walls only, no room nodes"}
  rooms_eqs: {run: [--mode, semantic, --no-room-structure], about: "walls and rooms with the paper's factors only (no parallel/perpendicular walls)"}
  point_plane: {run: [--mode, semantic, --point-plane], about: "walls and rooms plus point-on-wall factors for the map points on the walls"}
default_variants: [baseline, semantic]
# vs_baseline compares the two modes over the frames both runs tracked. On these
# single-seed cuts the semantic layer's effect swings by tens of percent with edits that
# move a run (corridor_small -22 % at 51d1121, +41 % at 4bda408 with the room-structure
# factor's sigma at 1 deg, +4 % here at 3 deg; seq01 -6 %, +62 %, -39 %), so the bounds
# below are regression bounds on this commit's figures, not the accuracy targets.
# The same commit moves them across machines too: the figures below came from one
# machine; a second one of the same kind (another CPU generation: OpenCV's and Embree's
# kernels are chosen by the CPU, libm's too) gave the same frames for marker_wall_small
# and seq05 but corridor_small semantic +36 % (walls only +48 %, the paper's factors
# +42 %), seq04 0.654 m / 0.836 m (+15 % over the common frames), seq06 0.687 / 0.767 m.
# The bounds hold on both (CI runs on either).
overall_gates:
  # the summed RMSEs of the eight scenes over their common frames: -4.5 % on the first
  # machine, +5.4 % on the second
  semantic: {vs_baseline: 0.10}
scenes:
  # Figures at the commit that set these bounds (SE(3) ATE RMSE, tracked share, semantic
  # against the baseline over the frames both tracked, that share) above each scene.
  # Semantic loop closure on by default (SlamOptions::semantic_loops) moved the semantic
  # runs, over the frames both modes tracked: corridor_small +37 -> +6 %, room_small +84 ->
  # +100 %, seq02 -19 -> -7 %, seq03 +0 -> +11 %, seq04 -7 -> -2 %, seq05 +9 -> +6 %, seq06
  # +15 -> -20 % (marker_wall_small and seq01 the same); the summed RMSEs of the nine
  # scenes -0.5 % against the baseline (+6.0 % before). Over three seeds the semantic
  # runs with it summed 7.28 m against 8.81 m without (README).
  # The map's scale along the path (eval's scale_per_m, baseline / semantic 5th-95th
  # percentiles, measured at 66bf3c2): marker_wall_small 0.80-1.11 / 0.82-1.08,
  # corridor_small 0.81-1.03 / 0.80-1.02 (its lowest, 0.72, at the first turn, 7 s),
  # seq01 0.98-1.05 / 0.97-1.05, seq02 0.80-1.04 / 0.76-1.04, seq03 0.41-1.10 (0.15 at
  # the turn before its loss, 14.5 s), seq04 0.20-1.24 / 0.44-1.09 (0.05 at the turn into
  # the door, 15 s), seq05 0.96-1.06 / 0.97-1.06, seq06 1.03-1.32 / 1.04-1.32 (a map
  # 15 % too large).
  # 0.141 m 99.7 % | semantic 0.116 m (-18 %, 99.7 %), walls 0.8 deg / 4.8 cm (started from
  # two views of its ambiguous markers; 0.138 m 91.9 % and 0.132 m before). Second machine,
  # a room's markers joining its wall up to 0.5 m off (WallOptions::room_max_offset_m):
  # semantic 0.116 m (-18 %), its eight markers one wall (three walls, 3 and 21 cm apart,
  # before), 2.2 deg / 6.5 cm
  - name: marker_wall_small
    fps: 15
    gates:
      baseline: {ate_rmse_m: 0.25, tracked_min: 0.95, scale_p5_min: 0.70, scale_p95_max: 1.25}
      semantic: {ate_rmse_m: 0.22, tracked_min: 0.95, vs_baseline: 0.05, wall_angle_median_deg: 3.0,
                 wall_offset_median_m: 0.08, wall_recall_min: 1.0, wall_precision_min: 1.0,
                 scale_p5_min: 0.70, scale_p95_max: 1.25}
  # 0.076 m 95.0 % | semantic 0.079 m (+4 %), 3 walls 3.1 deg / 2.9 cm, the corridor's
  # centre 4.6 cm | walls only 0.064 m (-16 %) | the paper's factors only 0.064 m (-16 %) |
  # + point-on-wall 0.051 m (-32 %), walls 6.1 deg / 4.2 cm. On the second machine:
  # 0.076 m 94.8 % | semantic 0.102 m (+36 %: it tracks through the east end's turn at
  # 36 s on 7 points where the baseline loses and resumes), 3 walls 0.38 deg / 2.2 cm
  # (through the poses' alignment; the ATE's made it 3.9 deg), centre 3.3 cm | walls only
  # 0.111 m (+48 %) | the paper's factors 0.108 m (+42 %) | + point-on-wall 0.079 m,
  # walls 0.36 deg / 5.3 cm. With room_max_offset_m: semantic 0.103 m (+37 %), walls only
  # and the paper's factors 0.109 m (+46 %), + point-on-wall 0.079 m; 3 walls of the 3
  # labelled ones reached (4 labelled: office/north's marker is not mapped), none split
  # 0.176 m 84.6 % (lost at the third corner, 13-16 s) | semantic 0.355 m (+84 % over the
  # frames both tracked, 96.4 %): its four walls all found (8.3 deg / 11 cm: the map turned
  # 11-17 deg too little or too much between opposite walls over the corners) and pulled
  # parallel by the room-structure factor; the scale's 5th percentile 0.70 / 0.30 (0.19 at
  # the third corner, 15.9 s); the room's centre 6.3 cm. In its own form (30 frames/s,
  # 4 spp): 0.199 m against 0.177 m (-11 %), both 100 % tracked.
  - name: room_small
    fps: 15
    gates:
      baseline: {ate_rmse_m: 0.30, tracked_min: 0.75, scale_p5_min: 0.55, scale_p95_max: 1.30}
      semantic: {ate_rmse_m: 0.50, tracked_min: 0.85, vs_baseline: 1.20, scale_p5_min: 0.20, scale_p95_max: 1.30,
                 wall_angle_median_deg: 12.0, wall_recall_min: 1.0, wall_precision_min: 1.0,
                 room_recall_min: 1.0, room_centre_median_m: 0.15}
  - name: corridor_small
    fps: 15
    variants: [baseline, semantic, walls, rooms_eqs, point_plane]
    gates:
      baseline: {ate_rmse_m: 0.15, tracked_min: 0.90, scale_p5_min: 0.70, scale_p95_max: 1.15}
      semantic: {ate_rmse_m: 0.15, tracked_min: 0.90, scale_p5_min: 0.70, scale_p95_max: 1.15, vs_baseline: 0.45, wall_angle_median_deg: 1.5,
                 wall_offset_median_m: 0.05, wall_recall_min: 1.0, wall_precision_min: 1.0,
                 room_recall_min: 1.0, room_centre_median_m: 0.07}
      walls: {ate_rmse_m: 0.15, vs_baseline: 0.60, wall_recall_min: 1.0, wall_precision_min: 1.0}
      rooms_eqs: {ate_rmse_m: 0.15, vs_baseline: 0.55, room_recall_min: 1.0, room_centre_median_m: 0.05}
      point_plane: {ate_rmse_m: 0.15, wall_angle_median_deg: 1.5, wall_offset_median_m: 0.08,
                    wall_recall_min: 1.0, wall_precision_min: 1.0}
  # 0.165 m 91.7 % | semantic 0.100 m (-39 %), 2 of 10 walls (9.2 deg / 10 cm), 1 of 2 rooms.
  # Second machine: 0.213 m | semantic 0.151 m (-29 %), the 3 labelled walls reached found
  # (0.47 deg / 4.1 cm), and a split: the landing's two markers (no room) on one wall, one
  # of them 50 deg off
  - name: seq01
    fps: 15
    end: 40
    gates:
      baseline: {ate_rmse_m: 0.30, tracked_min: 0.85, scale_p5_min: 0.85, scale_p95_max: 1.15}
      semantic: {ate_rmse_m: 0.20, tracked_min: 0.85, vs_baseline: 0.0, wall_recall_min: 1.0, wall_precision_min: 0.7,
                 room_recall_min: 1.0,
                 scale_p5_min: 0.85, scale_p95_max: 1.15}
  # 0.082 m 78.7 % | semantic 0.068 m (-17 %), 2 of 10 walls (7.9 deg / 9 cm), 1 of 2 rooms
  - name: seq02
    fps: 15
    end: 40
    gates:
      baseline: {ate_rmse_m: 0.20, tracked_min: 0.70, scale_p5_min: 0.65, scale_p95_max: 1.15}
      semantic: {ate_rmse_m: 0.17, tracked_min: 0.70, vs_baseline: 0.10, room_recall_min: 1.0, scale_p5_min: 0.65,
                 scale_p95_max: 1.15}
  # 0.474 m 39.4 % (lost in the first room) | semantic 0.474 m (+0 %: no wall formed)
  - name: seq03
    fps: 15
    end: 40
    gates:
      baseline: {ate_rmse_m: 1.0, tracked_min: 0.3, scale_p5_min: 0.30}
      semantic: {ate_rmse_m: 1.0, tracked_min: 0.3, vs_baseline: 0.25, scale_p5_min: 0.30}
  # 0.410 m 30.0 % (lost at the first door for good) | semantic 0.370 m 30.3 % (-6 %, 96 %),
  # no wall within the match bounds, 1 of 2 rooms, centre 23 cm | walls only 0.722 m
  # (+69 %) | the paper's factors only 0.722 m (+69 %). Second machine: 0.654 m | semantic
  # 0.836 m (+15 %), its 3 walls the 3 labelled ones reached, 7.5 deg / 1.0 m off (a map
  # drifted; walls are paired with the truth by their markers). With markers mapped from
  # one view only from 20 px on (SlamOptions::single_view_min_side_px; the marker through
  # the door was mapped from a 16 px view, 27-49 deg off): 0.559 m 28.7 % | semantic
  # 0.520 m (-7 %) | walls only and the paper's factors 0.442 m (-19 %); the scale's 5th
  # percentile 0.098 / 0.096 (the turn into the door), the rooms_eqs centre 21 cm
  - name: seq04
    fps: 15
    variants: [baseline, semantic, walls, rooms_eqs]
    gates:
      baseline: {ate_rmse_m: 1.0, tracked_min: 0.25, scale_p5_min: 0.08}
      # With semantic loops on (the default since this bound was set): 0.741 m over 32.2 %
      # (-2.4 % over the frames both tracked), the room's centre 0.47 m off: a semantic loop
      # at 9.5 s, and the track goes on a little further into the door's scale collapse
      semantic: {ate_rmse_m: 1.0, tracked_min: 0.25, vs_baseline: 0.25, wall_recall_min: 1.0, room_recall_min: 1.0,
                 room_centre_median_m: 0.60, scale_p5_min: 0.08}
      walls: {ate_rmse_m: 1.5, tracked_min: 0.25}
      rooms_eqs: {ate_rmse_m: 1.5, tracked_min: 0.25, room_recall_min: 1.0, room_centre_median_m: 0.25}
  # 0.078 m 50.7 % (lost at 12 s facing a wall close up, at the end of the first aisle) |
  # semantic 0.080 m (+3 %). With semantic loops (two, at 20.5 and 24.0 s): 0.169 m over
  # 56.2 % (+6 % over the frames both tracked: the frames it tracks beyond the baseline's
  # carry the error)
  - name: seq05
    fps: 15
    end: 40
    gates:
      baseline: {ate_rmse_m: 0.15, tracked_min: 0.45, scale_p5_min: 0.85, scale_p95_max: 1.15}
      semantic: {ate_rmse_m: 0.22, tracked_min: 0.45, vs_baseline: 0.15, scale_p5_min: 0.85, scale_p95_max: 1.15}
  # 0.732 m 48.3 % (lost at 19 s, the first corner; a map 13 % too large: Sim(3) 0.15 m) |
  # semantic 0.759 m (+4 %), 2 of 22 walls (0.9 deg / 5 cm)
  - name: seq06
    fps: 15
    end: 40
    gates:
      baseline: {ate_rmse_m: 1.0, tracked_min: 0.40, scale_p5_min: 0.90, scale_p95_max: 1.45}
      semantic: {ate_rmse_m: 1.0, tracked_min: 0.40, vs_baseline: 0.25, scale_p5_min: 0.90, scale_p95_max: 1.45}
