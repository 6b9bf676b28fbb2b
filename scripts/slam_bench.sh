#!/usr/bin/env bash
# Whole-run SLAM throughput on the small scenes: renders them once (cached in
# out/bench/, reused when unchanged), runs `mhslam run` in baseline mode and prints
# frames/s and the per-stage median / 95th percentile from stats.json.
#   scripts/slam_bench.sh [build-dir]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
mhslam="$build/apps/mhslam"
out=out/bench
mkdir -p "$out"
for scene in marker_wall_small corridor_small; do
  "$mhslam" render "scenes/$scene.yaml" -o "$out/$scene" --quiet
  "$mhslam" run "$out/$scene" --mode baseline -o "$out/$scene-base" --quiet
  /usr/bin/python3 - "$scene" "$out/$scene-base/stats.json" <<'PY'
import json, sys
scene, path = sys.argv[1], sys.argv[2]
s = json.load(open(path))
t = s["totals"]
print(f"{scene}: {t['frames']} frames, {t['fps']:.1f} frames/s whole run, tracked {100 * t['tracked_ratio']:.1f} %")
for stage, v in s["timing"].items():
    print(f"  {stage:22s} median {v['median_ms']:7.2f} ms   p95 {v['p95_ms']:7.2f} ms   total {v['total_s']:6.2f} s")
PY
done
