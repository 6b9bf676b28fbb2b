include(GoogleTest)

# Shared helpers for tests: matchers and deterministic synthetic trajectories.
add_library(mhslam_testing STATIC testing.cpp)
target_link_libraries(mhslam_testing PUBLIC mhslam_core GTest::gtest GTest::gmock PRIVATE mhslam_warnings)
target_compile_definitions(mhslam_testing PRIVATE
  MHSLAM_TESTDATA_DIR="${MHSLAM_TESTDATA_DIR}"
  MHSLAM_CLI="$<TARGET_FILE:mhslam>"
  MHSLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Rendered sequences the tests share, in the build tree unless $MHSLAM_TEST_CACHE names
# another folder (scripts/test.sh keeps them across checkouts; the reuse key holds the
# renderer's sources, so a stale one is never taken).
target_compile_definitions(mhslam_testing PRIVATE MHSLAM_TEST_CACHE_DEFAULT="${CMAKE_BINARY_DIR}/test_cache")

# ... and for tests that need a rendered sequence folder
add_library(mhslam_testing_synth STATIC testing_synth.cpp)
target_link_libraries(mhslam_testing_synth PUBLIC mhslam_testing PRIVATE mhslam_synth mhslam_warnings)

function(mhslam_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE mhslam_testing GTest::gtest_main ${ARGN} nlohmann_json::nlohmann_json mhslam_warnings)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

mhslam_test(trajectory_io_test)
mhslam_test(calibration_test)
mhslam_test(pose_test)
mhslam_test(associate_test mhslam_eval)
mhslam_test(align_test mhslam_eval)
mhslam_test(pose_error_test mhslam_eval)
mhslam_test(evo_reference_test mhslam_eval)
mhslam_test(synth_scene_test mhslam_synth)
mhslam_test(synth_lidar_test mhslam_synth)
mhslam_test(synth_bag_test mhslam_testing_synth mhslam_synth mhslam_rosbag opencv_imgcodecs)
mhslam_test(synth_render_test mhslam_synth opencv_aruco opencv_calib3d opencv_imgproc)
mhslam_test(reference_walls_test mhslam_eval mhslam_synth)
mhslam_test(slam_frontend_test mhslam_testing_synth mhslam_slam mhslam_synth opencv_imgcodecs opencv_imgproc opencv_calib3d)
mhslam_test(slam_orb_test mhslam_slam mhslam_synth opencv_features2d opencv_imgproc)
mhslam_test(wall_metrics_test mhslam_eval mhslam_synth)
mhslam_test(slam_bag_test mhslam_testing_synth mhslam_slam mhslam_synth opencv_imgcodecs opencv_imgproc)
mhslam_test(slam_rooms_test mhslam_slam Ceres::ceres)
mhslam_test(slam_loop_test mhslam_slam)
mhslam_test(slam_marker_consistency_test mhslam_slam)
mhslam_test(slam_rolling_shutter_test mhslam_slam mhslam_synth opencv_imgproc)
mhslam_test(slam_place_recognition_test mhslam_testing_synth mhslam_slam mhslam_synth opencv_imgproc)
mhslam_test(slam_map_io_test mhslam_testing_synth mhslam_slam mhslam_synth)
add_dependencies(slam_map_io_test mhslam)
mhslam_test(eval_match_truth_test mhslam_testing_synth mhslam_slam mhslam_synth mhslam_eval)
mhslam_test(cli_test)
add_dependencies(cli_test mhslam)
# The SLAM run tests share one rendered sequence cached (TestCacheDir; rendered by
# the first test process, reused by the others: the lock keeps them from racing).
add_executable(slam_system_test slam_system_test.cpp)
target_link_libraries(slam_system_test PRIVATE mhslam_testing mhslam_testing_synth mhslam_synth GTest::gtest_main mhslam_slam mhslam_eval
                      Ceres::ceres nlohmann_json::nlohmann_json opencv_aruco opencv_imgproc mhslam_warnings)
gtest_discover_tests(slam_system_test DISCOVERY_TIMEOUT 60 PROPERTIES RESOURCE_LOCK rendered_marker_wall)
add_dependencies(slam_system_test mhslam)

# Every input kind of `mhslam run` on one rendered sequence (cached like the above).
add_executable(slam_inputs_test slam_inputs_test.cpp)
target_link_libraries(slam_inputs_test PRIVATE mhslam_testing mhslam_synth GTest::gtest_main mhslam_slam mhslam_eval
                      opencv_videoio opencv_imgcodecs nlohmann_json::nlohmann_json mhslam_warnings)
gtest_discover_tests(slam_inputs_test DISCOVERY_TIMEOUT 60 PROPERTIES RESOURCE_LOCK rendered_inputs)

# `mhslam eval SEQ OUT` on runs made from the truth with known errors (cached render).
add_executable(eval_run_test eval_run_test.cpp)
target_link_libraries(eval_run_test PRIVATE mhslam_testing mhslam_synth GTest::gtest_main mhslam_eval opencv_imgcodecs
                      nlohmann_json::nlohmann_json mhslam_warnings)
gtest_discover_tests(eval_run_test DISCOVERY_TIMEOUT 60 PROPERTIES RESOURCE_LOCK rendered_eval)
add_dependencies(eval_run_test mhslam)

# The regression suite: profiles, job lists and merges (fast), and end to end on small
# cuts of the scenes (render + run through the CLI; the seq04 render is cached).
add_executable(suite_test suite_test.cpp)
target_link_libraries(suite_test PRIVATE mhslam_testing mhslam_suite GTest::gtest_main nlohmann_json::nlohmann_json
                      mhslam_warnings)
gtest_discover_tests(suite_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
add_dependencies(suite_test mhslam)

mhslam_test(map_view_test mhslam_eval opencv_imgcodecs)
add_dependencies(map_view_test mhslam)

# The fuzzers' regression inputs (tests/fuzz_regressions/, scripts/fuzz.sh).
mhslam_test(fuzz_regression_test mhslam_fuzz_targets)
