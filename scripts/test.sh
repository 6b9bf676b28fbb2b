#!/usr/bin/env bash
# The README's test command: install dependencies, configure, build on both cores,
# run every test with CTest. Non-zero exit on any failure.
#   scripts/test.sh              Release build in build/
#   scripts/test.sh --sanitize   ASan + UBSan build in build-sanitize/
set -euo pipefail
cd "$(dirname "$0")/.."

build_dir=build
cmake_args=(-DCMAKE_BUILD_TYPE=Release -DMHSLAM_WERROR=ON)
for arg in "$@"; do
  case "$arg" in
    --sanitize) build_dir=build-sanitize
                cmake_args=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DMHSLAM_SANITIZE=ON -DMHSLAM_BUILD_BENCH=OFF) ;;
    -h|--help) sed -n '2,6p' "$0"; exit 0 ;;
    *) echo "test.sh: unknown argument '$arg'" >&2; exit 2 ;;
  esac
done

bash scripts/install-deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
cmake -S . -B "$build_dir" "${cmake_args[@]}" -DPython3_EXECUTABLE=/usr/bin/python3 --no-warn-unused-cli >/dev/null
cmake --build "$build_dir" -j"$jobs"
cd "$build_dir"
ctest --output-on-failure -j"$jobs"
