find_package(yaml-cpp REQUIRED)
add_library(mhslam_core
  aruco_dictionary.cpp
  calibration.cpp
  error.cpp
  file_util.cpp
  pose.cpp
  progress.cpp
  trajectory.cpp
  trajectory_io.cpp
  yaml_reader.cpp)
add_library(mhslam::core ALIAS mhslam_core)
target_include_directories(mhslam_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(mhslam_core
  PUBLIC Eigen3::Eigen yaml-cpp
  PRIVATE opencv_core mhslam_warnings)
