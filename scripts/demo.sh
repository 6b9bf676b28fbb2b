#!/usr/bin/env bash
# The README's first command: sets up a fresh Debian 12 machine and runs the main job.
#
# It builds mhslam, evaluates the reference trajectories of ../shared/testdata (TUM
# RGB-D fr2_desk with ORB-SLAM2 estimates, as shipped with evo: the evaluation agrees
# with evo and the TUM tools), renders the small corridor and extracts its LiDAR walls,
# then runs the suite's demo profile: the small marker wall rendered, the SLAM in both
# modes, evaluated, Table II printed and plotted. Results go to out/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)

testdata=${MHSLAM_TESTDATA:-$repo/../shared/testdata}
traj=$testdata/trajectories
if [ ! -f "$traj/fr2_desk_groundtruth.txt" ]; then
  echo "demo: the shared reference data is absent: expected $traj/fr2_desk_groundtruth.txt" >&2
  echo "demo: (it lives in ../shared/testdata beside the checkout; set MHSLAM_TESTDATA to its folder)" >&2
  exit 1
fi

bash scripts/install-deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
out=$repo/out/demo
mkdir -p "$out"
# The build's progress as one line on a terminal (a line every 10 % otherwise); its
# whole output in build.log, and the end of it on stderr if it fails.
log=$out/build.log
echo "demo: building mhslam on $jobs cores (a first build takes minutes; log: $log)" >&2
progress() {
  awk -v tty="$1" '
    match($0, /^\[ *[0-9]+%\]/) {
      pct = substr($0, RSTART + 1, RLENGTH - 3) + 0
      if (tty) { printf "\r\033[Kdemo: build %3d %%", pct > "/dev/stderr"; fflush("/dev/stderr") }
      else if (pct >= last + 10) { printf "demo: build %3d %%\n", pct > "/dev/stderr"; last = pct }
    }
    END { if (tty) printf "\n" > "/dev/stderr" }'
}
tty=0
[ -t 2 ] && tty=1
if ! { cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DPython3_EXECUTABLE=/usr/bin/python3 --no-warn-unused-cli &&
       cmake --build build -j"$jobs" --target mhslam; } 2>&1 | tee "$log" | progress "$tty"; then
  echo "demo: the build failed; the end of $log:" >&2
  tail -n 40 "$log" >&2
  exit 1
fi
mhslam=$repo/build/apps/mhslam
gt=$traj/fr2_desk_groundtruth.txt
echo "demo: evaluating fr2_desk trajectories from $traj" >&2
# evo_ape tum gt est --align
"$mhslam" eval ate "$gt" "$traj/fr2_desk_ORB.txt" --align se3 --json "$out/orb_se3.json" -q 2>/dev/null
# TUM evaluate_ate.py (greedy one-to-one association within 0.02 s)
"$mhslam" eval ate "$gt" "$traj/fr2_desk_ORB.txt" --associate one-to-one --json "$out/orb_tum.json" -q 2>/dev/null
# monocular keyframes: arbitrary scale, so Sim(3)
"$mhslam" eval ate "$gt" "$traj/fr2_desk_ORB_kf_mono.txt" --align sim3 --json "$out/kf_mono_sim3.json" \
  --save-aligned "$out/kf_mono_aligned.txt" -q 2>/dev/null
# rotation error of the RGB-D estimate
"$mhslam" eval ate "$gt" "$traj/fr2_desk_ORB.txt" -r angle_deg --json "$out/orb_angle.json" -q 2>/dev/null
# drift per metre travelled
"$mhslam" eval rpe "$gt" "$traj/fr2_desk_ORB.txt" --delta 1 --delta-unit m --json "$out/orb_rpe_1m.json" -q 2>/dev/null

/usr/bin/python3 - "$out" <<'PY' | tee "$out/table.md"
import json, os, sys
out = sys.argv[1]
rows = [
    ("ORB-SLAM2 RGB-D, every frame", "orb_se3.json", "evo_ape --align"),
    ("ORB-SLAM2 RGB-D, every frame", "orb_tum.json", "TUM evaluate_ate.py"),
    ("ORB-SLAM2 monocular keyframes", "kf_mono_sim3.json", "evo_ape --align --correct_scale"),
    ("ORB-SLAM2 RGB-D, rotation (deg)", "orb_angle.json", "evo_ape -r angle_deg --align"),
]
print("fr2_desk (TUM RGB-D) against motion-capture ground truth\n")
print("| estimate | as | association | alignment | pairs | RMSE | mean | median | STD | max | scale |")
print("|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|")
for name, f, like in rows:
    j = json.load(open(os.path.join(out, f)))
    unit = j["unit"] or "-"
    print(f"| {name} | {like} | {j['association']} | {j['alignment']} | {j['pairs']} | "
          f"{j['rmse']:.6f} {unit} | {j['mean']:.6f} | {j['median']:.6f} | {j['std']:.6f} | {j['max']:.6f} | {j['scale']:.6f} |")
r = json.load(open(os.path.join(out, "orb_rpe_1m.json")))
t, a = r["translation_m"], r["rotation_deg"]
print(f"\nRPE over 1 m of path ({t['pairs']} pairs): translation RMSE {t['rmse']:.6f} m, "
      f"rotation RMSE {a['rmse']:.4f} deg")
PY
# A small synthetic sequence with exact ground truth, and its LiDAR reference walls.
"$mhslam" render scenes/corridor_small.yaml -o "$out/corridor_small" --frames 90 --quiet
echo
echo "Rendered scenes/corridor_small.yaml (90 frames) into $out/corridor_small; walls of its LiDAR reference:"
"$mhslam" eval planes "$out/corridor_small/lidar.pcd" --json "$out/corridor_small_planes.json"
# The SLAM on a small rendered scene, both modes, through the regression suite (render,
# run, evaluate, Table II, plots, gates): scenes/profiles/demo.yaml.
echo
echo "SLAM on scenes/marker_wall_small.yaml, both modes, evaluated against the exact ground truth (mhslam suite):"
"$mhslam" suite --profile demo -o "$out/suite" --jobs "$jobs"
cp "$out/suite/ate.md" "$out/ate.md"
echo "demo: Table II form in $out/suite/ate.md, plots in $out/suite/plots/, everything on $out/suite/index.md" >&2
echo "demo: results in $out" >&2
