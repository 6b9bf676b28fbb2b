#!/usr/bin/env bash
# The README's test command: install dependencies, configure, build on both cores,
# run every test with CTest, then the regression suite's ci profile (its gates).
# Non-zero exit on any failure.
#   scripts/test.sh                   Release build in build/, tests, suite into build/suite-ci/
#   scripts/test.sh --sanitize        ASan + UBSan build in build-sanitize/, every test
#   scripts/test.sh --sanitize --quick  ... without the whole-sequence SLAM runs (CI runs this)
#   scripts/test.sh --no-suite        tests only
# Compiles go through ccache when it is there (install-deps installs it): a checkout in
# another folder reuses the objects (CCACHE_BASEDIR), so CI rebuilds only what changed.
# Rendered test and suite sequences are kept the same way, in $MHSLAM_CACHE (default
# ~/.cache/mhslam), one folder per build kind: a render is reused only when its key
# (scene text, options, a hash of the renderer's sources, compiler and libraries) is
# the same, so a changed renderer renders anew. MHSLAM_CACHE="$PWD/build/cache" keeps
# them in the checkout.
set -euo pipefail
cd "$(dirname "$0")/.."

build_dir=build
cmake_args=(-DCMAKE_BUILD_TYPE=Release -DMHSLAM_WERROR=ON)
suite=1
quick=0
for arg in "$@"; do
  case "$arg" in
    --sanitize) build_dir=build-sanitize
                cmake_args=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DMHSLAM_SANITIZE=ON -DMHSLAM_BUILD_BENCH=OFF -DMHSLAM_WERROR=ON)
                suite=0 ;;
    --quick) quick=1 ;;
    --no-suite) suite=0 ;;
    -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
    *) echo "test.sh: unknown argument '$arg'" >&2; exit 2 ;;
  esac
done

bash scripts/install-deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
if command -v ccache >/dev/null; then
  export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=true
  cmake_args+=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
fi
cmake -S . -B "$build_dir" "${cmake_args[@]}" -DPython3_EXECUTABLE=/usr/bin/python3 --no-warn-unused-cli >/dev/null
cmake --build "$build_dir" -j"$jobs"
cache="${MHSLAM_CACHE:-${XDG_CACHE_HOME:-${HOME:-/tmp}/.cache}/mhslam}/$build_dir"
mkdir -p "$cache"
export MHSLAM_TEST_CACHE="$cache/test_cache"
status=0
if [ "$build_dir" = build-sanitize ]; then
  # Leaks inside system libraries (OSMesa keeps its dispatch tables) are theirs, not ours.
  export LSAN_OPTIONS="suppressions=$PWD/tests/lsan.supp:print_suppressions=0"
  export UBSAN_OPTIONS="print_stacktrace=1"
fi
exclude=()
# --quick: the tests that run the SLAM over a whole sequence (the accuracy runs, the
# suite's end to end, every input kind, the map files a run saves: minutes each under
# the sanitizers) stay for the Release build; every parser with its fuzz regressions,
# the damaged bags, the renderer, the front end, the factors and the eval run.
[ "$quick" = 1 ] && exclude=(-E '^(SlamRun|SuiteEndToEnd|MapFile|Inputs)\.')
(cd "$build_dir" && ctest --output-on-failure -j"$jobs" "${exclude[@]}") || status=$?
if [ "$suite" = 1 ]; then
  # Rendered sequences are cached beside the tests' (the seq04 cut is shared with
  # suite_test); exit status 3 names every gate that failed.
  "$build_dir/apps/mhslam" suite --profile ci -o "$build_dir/suite-ci" \
    --cache "$MHSLAM_TEST_CACHE/suite_sequences" --jobs "$jobs" || status=$?
fi
exit "$status"
