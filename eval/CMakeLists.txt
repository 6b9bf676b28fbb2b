find_package(yaml-cpp REQUIRED)
add_library(mhslam_eval
  align.cpp
  associate.cpp
  gt_map.cpp
  pose_error.cpp
  reference_walls.cpp
  report.cpp
  run_metrics.cpp
  tables.cpp
  statistics.cpp
  wall_metrics.cpp)
add_library(mhslam::eval ALIAS mhslam_eval)
target_link_libraries(mhslam_eval
  PUBLIC mhslam_core
  PRIVATE nlohmann_json::nlohmann_json yaml-cpp mhslam_warnings)
# PCL (its VTK needs MPI's C target); only reference_walls.cpp includes PCL headers.
find_package(MPI COMPONENTS C)
find_package(PCL 1.10 REQUIRED COMPONENTS common io filters features search segmentation sample_consensus kdtree)
target_link_libraries(mhslam_eval PRIVATE ${PCL_LIBRARIES})
