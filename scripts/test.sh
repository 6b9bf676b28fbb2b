#!/usr/bin/env bash
# The README's test command: install dependencies, configure, build on both cores,
# run every test with CTest, then the regression suite's ci profile (its gates).
# Non-zero exit on any failure.
#   scripts/test.sh              Release build in build/, tests, suite into build/suite-ci/
#   scripts/test.sh --sanitize   ASan + UBSan build in build-sanitize/, tests only
#   scripts/test.sh --no-suite   tests only
set -euo pipefail
cd "$(dirname "$0")/.."

build_dir=build
cmake_args=(-DCMAKE_BUILD_TYPE=Release -DMHSLAM_WERROR=ON)
suite=1
for arg in "$@"; do
  case "$arg" in
    --sanitize) build_dir=build-sanitize
                cmake_args=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DMHSLAM_SANITIZE=ON -DMHSLAM_BUILD_BENCH=OFF)
                suite=0 ;;
    --no-suite) suite=0 ;;
    -h|--help) sed -n '2,8p' "$0"; exit 0 ;;
    *) echo "test.sh: unknown argument '$arg'" >&2; exit 2 ;;
  esac
done

bash scripts/install-deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
cmake -S . -B "$build_dir" "${cmake_args[@]}" -DPython3_EXECUTABLE=/usr/bin/python3 --no-warn-unused-cli >/dev/null
cmake --build "$build_dir" -j"$jobs"
status=0
(cd "$build_dir" && ctest --output-on-failure -j"$jobs") || status=$?
if [ "$suite" = 1 ]; then
  # Rendered sequences are cached beside the tests' (the seq04 cut is shared with
  # suite_test); exit status 3 names every gate that failed.
  "$build_dir/apps/mhslam" suite --profile ci -o "$build_dir/suite-ci" \
    --cache "$build_dir/test_cache/suite_sequences" --jobs "$jobs" || status=$?
fi
exit "$status"
