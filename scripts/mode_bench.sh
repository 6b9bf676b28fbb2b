#!/usr/bin/env bash
# What the semantic layer costs: whole-run time of `mhslam run --mode semantic` against
# `--mode baseline` on the same sequence (issue 6's bound: at most 10 % more). Renders
# each scene once in the ci profile's form (15 frames/s, 1 sample a pixel, seed 1, grey;
# seq03 its first 40 s; cached in out/bench/, reused when unchanged), then runs the two
# modes in turn, REPS times each, one run at a time, and prints per mode the median,
# minimum and maximum of the run's wall time (stats.json totals.seconds: frames read,
# tracked, mapped, and the final optimisation; not the writing of the outputs), the
# frames/s and the tracked share, the per-stage medians, and the ratio semantic /
# baseline of the medians and the median of the pairwise ratios.
#   scripts/mode_bench.sh [--build DIR] [--reps N] [SCENE...]   (default: seq03 seq04, 5)
set -euo pipefail
cd "$(dirname "$0")/.."
build=build
reps=5
scenes=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --build) build=$2; shift 2 ;;
    --reps) reps=$2; shift 2 ;;
    -h|--help) sed -n '2,11p' "$0"; exit 0 ;;
    -*) echo "mode_bench.sh: unknown option $1 (expected --build DIR, --reps N, scene names)" >&2; exit 2 ;;
    *) scenes+=("$1"); shift ;;
  esac
done
[[ ${#scenes[@]} -gt 0 ]] || scenes=(seq03 seq04)
[[ "$reps" =~ ^[1-9][0-9]*$ ]] || { echo "mode_bench.sh: --reps wants a positive integer, got '$reps'" >&2; exit 2; }
mhslam="$build/apps/mhslam"
[[ -x "$mhslam" ]] || { echo "mode_bench.sh: $mhslam not built (make -C $build mhslam)" >&2; exit 2; }
out=out/bench
mkdir -p "$out"
for scene in "${scenes[@]}"; do
  [[ -f "scenes/$scene.yaml" ]] || { echo "mode_bench.sh: no scene scenes/$scene.yaml" >&2; exit 2; }
  extra=()
  [[ "$scene" == seq0[1235] || "$scene" == seq06 ]] && extra=(--end 40)  # the ci form
  seq="$out/${scene}_ci"
  "$mhslam" render "scenes/$scene.yaml" -o "$seq" --fps 15 --spp 1 --seed 1 --grey --quiet "${extra[@]}"
  for ((i = 1; i <= reps; ++i)); do
    for mode in baseline semantic; do
      "$mhslam" run "$seq" --mode "$mode" -o "$out/${scene}_ci-$mode-$i" --quiet
    done
  done
  /usr/bin/python3 - "$scene" "$out/${scene}_ci" "$reps" <<'PY'
import json, statistics as st, sys
scene, prefix, reps = sys.argv[1], sys.argv[2], int(sys.argv[3])
runs = {m: [json.load(open(f"{prefix}-{m}-{i}/stats.json")) for i in range(1, reps + 1)] for m in ("baseline", "semantic")}
print(f"{scene} (ci form), {reps} runs a mode:")
med = {}
for m, ss in runs.items():
    secs = [s["totals"]["seconds"] for s in ss]
    med[m] = st.median(secs)
    t = ss[0]["totals"]
    print(f"  {m:9s} {med[m]:6.2f} s median ({min(secs):.2f}-{max(secs):.2f}), {t['frames'] / med[m]:5.1f} frames/s, "
          f"{100 * t['tracked_ratio']:.1f} % tracked, {t['keyframes']} keyframes")
    for stage in ss[0]["timing"]:
        tot = st.median(s["timing"][stage]["total_s"] for s in ss)
        p50 = st.median(s["timing"][stage]["median_ms"] for s in ss)
        p95 = st.median(s["timing"][stage]["p95_ms"] for s in ss)
        print(f"    {stage:20s} total {tot:6.2f} s   median {p50:6.2f} ms   p95 {p95:6.2f} ms")
    gba = [s["global_ba"]["ms"] for s in ss if s.get("global_ba")]
    if gba:
        print(f"    {'final global BA':20s} {st.median(gba) / 1000:6.2f} s")
pairs = [b["totals"]["seconds"] and s["totals"]["seconds"] / b["totals"]["seconds"] for b, s in zip(runs["baseline"], runs["semantic"])]
print(f"  semantic / baseline: {med['semantic'] / med['baseline']:.3f} (medians), {st.median(pairs):.3f} (median of the pairs)")
PY
done
