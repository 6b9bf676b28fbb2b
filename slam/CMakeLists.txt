find_package(yaml-cpp REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d features2d aruco videoio)


add_library(mhslam_slam
  ba_costs.cpp
  bag_records.cpp
  bag_source.cpp
  frame.cpp
  frontend.cpp
  map.cpp
  map_io.cpp
  marker_consistency.cpp
  marker_detector.cpp
  optimizer.cpp
  orb_extractor.cpp
  pose_graph.cpp
  room_dictionary.cpp
  run.cpp
  se3.cpp
  sequence.cpp
  sources.cpp
  system.cpp
  place_recognition.cpp
  rolling_shutter.cpp
  undistort.cpp
  rooms.cpp
  walls.cpp)
add_library(mhslam::slam ALIAS mhslam_slam)
target_link_libraries(mhslam_slam
  PUBLIC mhslam_core opencv_core
  PRIVATE yaml-cpp Ceres::ceres nlohmann_json::nlohmann_json Threads::Threads opencv_imgproc opencv_imgcodecs opencv_calib3d opencv_features2d opencv_aruco opencv_videoio mhslam_warnings)
target_link_libraries(mhslam_slam PRIVATE mhslam_rosbag roslz4 bz2)

# Descriptor matching is popcounts: on x86-64 the slam library uses the POPCNT
# instruction (every x86-64 CPU since 2008; System checks for it at start). Without the
# flag, GCC calls libgcc for each popcount, ten times slower (slam/frame.h).
option(MHSLAM_POPCNT "Build slam/ with -mpopcnt on x86-64" ON)
if(MHSLAM_POPCNT AND CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-mpopcnt MHSLAM_HAVE_MPOPCNT)
  if(MHSLAM_HAVE_MPOPCNT)
    target_compile_options(mhslam_slam PRIVATE -mpopcnt)
  endif()
endif()
