# The demo's profile (scripts/demo.sh): the small marker wall, whole, at the camera's
# 30 frames/s and 1 sample a pixel, in both modes.
profile: demo
description: >-
  scenes/marker_wall_small.yaml (22 s, 663 frames, 30 frames/s, 1 sample a pixel), baseline
  and semantic mode.
seeds: 1
spp: 1
variants:
  baseline: {run: [--mode, baseline], about: "UcoSLAM-style ORB + marker SLAM"}
  semantic: {run: [--mode, semantic], about: "walls and rooms"}
scenes:
  - name: marker_wall_small
    gates:
      baseline: {ate_rmse_m: 0.2, tracked_min: 0.9}
      semantic: {ate_rmse_m: 0.2, tracked_min: 0.9, vs_baseline: 0.05}
