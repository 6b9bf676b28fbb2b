#!/usr/bin/env bash
# libFuzzer on every parser mhslam points at other people's files (fuzz/fuzz_targets.h):
#   scripts/fuzz.sh                 60 s per target, all targets
#   scripts/fuzz.sh 600 scene bag   10 minutes each for these
# Builds the targets with clang + ASan + UBSan in build-fuzz/, makes seed inputs with
# the normal build (a rendered sequence, a run, its saved map, a one-frame bag) and the
# repository's scene files and the shared test data, then runs each target for the
# given time. Inputs that crash land in build-fuzz/crashes/<target>/: fix the bug and
# keep the input in tests/fuzz_regressions/<target>/ (fuzz_regression_test replays them).
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)
seconds=${1:-60}
[ $# -gt 0 ] && shift
all=(trajectory calibration room_dictionary scene profile map_file map_ply bag matches)
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=("${all[@]}")
jobs=$(nproc 2>/dev/null || echo 2)
testdata=${MHSLAM_TESTDATA:-$repo/../shared/testdata}

bash scripts/install-deps.sh
# Seeds from the normal build: what mhslam itself writes.
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DPython3_EXECUTABLE=/usr/bin/python3 --no-warn-unused-cli >/dev/null
cmake --build build -j"$jobs" --target mhslam >/dev/null
seeds=build-fuzz/seeds
if [ ! -f "$seeds/done-2" ]; then
  rm -rf "$seeds"
  mkdir -p "$seeds"/{trajectory,calibration,room_dictionary,map_file,map_ply,bag}
  build/apps/mhslam render scenes/marker_wall_small.yaml -o "$seeds/seq" --frames 12 --spp 1 --grey --quiet
  build/apps/mhslam render scenes/marker_wall_small.yaml -o "$seeds/seq1" --frames 1 --spp 1 --grey --bag --quiet
  build/apps/mhslam run "$seeds/seq" -o "$seeds/run" --mode semantic --save-map "$seeds/map_file/map.bin" --quiet
  cp "$seeds/seq/camera.yaml" "$seeds/calibration/"
  cp "$seeds/seq/rooms.yaml" "$seeds/room_dictionary/"
  cp "$seeds/seq/groundtruth.txt" "$seeds/run/trajectory.txt" "$seeds/run/keyframes.txt" "$seeds/trajectory/"
  cp "$seeds/run/map.ply" "$seeds/map_ply/"
  cp "$seeds/seq1/sequence.bag" "$seeds/bag/"
  # the record reader's paths: compressed chunks, a bag cut short, one never indexed
  for c in bz2 lz4; do
    build/apps/mhslam render scenes/marker_wall_small.yaml -o "$seeds/seq1_$c" --frames 1 --spp 1 --grey \
      --bag-compression "$c" --quiet
    cp "$seeds/seq1_$c/sequence.bag" "$seeds/bag/sequence_$c.bag"
  done
  bytes=$(stat -c %s "$seeds/bag/sequence.bag")
  head -c $((bytes * 2 / 3)) "$seeds/bag/sequence.bag" > "$seeds/bag/cut.bag"
  lz4_bytes=$(stat -c %s "$seeds/bag/sequence_lz4.bag")
  head -c $((lz4_bytes * 2 / 3)) "$seeds/bag/sequence_lz4.bag" > "$seeds/bag/cut_lz4.bag"
  touch "$seeds/done-2"
fi
extra() {  # the seed folders of a target (the repository's and the shared data's, read in place)
  case "$1" in
    trajectory) echo "$seeds/trajectory ${testdata}/trajectories" ;;
    room_dictionary) echo "$seeds/room_dictionary ${testdata}/rooms" ;;
    scene) echo "scenes" ;;
    profile) echo "scenes/profiles" ;;
    matches) echo "tests/fuzz_regressions/matches" ;;  # the target's truth is its own (a wall, a walk)
    bag) echo "$seeds/bag ${testdata}/bags" ;;
    *) echo "$seeds/$1" ;;
  esac
}

CC=clang CXX=clang++ cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMHSLAM_FUZZ=ON \
  -DMHSLAM_BUILD_TESTS=OFF -DMHSLAM_BUILD_BENCH=OFF -DPython3_EXECUTABLE=/usr/bin/python3 --no-warn-unused-cli >/dev/null
cmake --build build-fuzz -j"$jobs" --target $(printf 'fuzz_%s ' "${targets[@]}")

status=0
for t in "${targets[@]}"; do
  corpus=build-fuzz/corpus/$t
  mkdir -p "$corpus" "build-fuzz/crashes/$t"
  dirs=()
  for d in $(extra "$t"); do [ -d "$d" ] && dirs+=("$d"); done
  echo "fuzz: $t for ${seconds} s (seeds: ${dirs[*]:-none})" >&2
  ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=1 UBSAN_OPTIONS=print_stacktrace=1 \
    "build-fuzz/fuzz/fuzz_$t" "$corpus" "${dirs[@]}" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=3072 \
    -max_len=1048576 -artifact_prefix="build-fuzz/crashes/$t/" -print_final_stats=1 2> "build-fuzz/fuzz_$t.log" \
    || { status=1; echo "fuzz: $t FOUND A FAILURE: build-fuzz/crashes/$t/ (log build-fuzz/fuzz_$t.log)" >&2; }
  grep -E "stat::number_of_executed_units|stat::peak_rss_mb" "build-fuzz/fuzz_$t.log" | tr '\n' ' ' >&2 || true
  echo >&2
done
exit "$status"
