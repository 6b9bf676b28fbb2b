# The parsers as fuzz entry points (fuzz_targets.h): a library in every build, replayed
# on tests/fuzz_regressions/ by fuzz_regression_test; with MHSLAM_FUZZ (clang;
# scripts/fuzz.sh configures build-fuzz/) one libFuzzer binary per entry. Every library
# is then instrumented (-fsanitize=fuzzer-no-link, ASan, UBSan: the top-level CMakeLists).
add_library(mhslam_fuzz_targets STATIC fuzz_targets.cpp)
target_link_libraries(mhslam_fuzz_targets PUBLIC mhslam_core mhslam_eval mhslam_slam mhslam_synth mhslam_suite
                      PRIVATE mhslam_warnings)
if(MHSLAM_FUZZ)
  foreach(entry Trajectory Calibration RoomDictionary Scene Profile MapFile MapPly Bag Matches)
    string(REGEX REPLACE "([a-z])([A-Z])" "\\1_\\2" name "${entry}")
    string(TOLOWER "${name}" name)
    add_executable(fuzz_${name} fuzz_main.cpp)
    target_compile_definitions(fuzz_${name} PRIVATE MHSLAM_FUZZ_TARGET=${entry})
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    target_link_libraries(fuzz_${name} PRIVATE mhslam_fuzz_targets)
  endforeach()
endif()
