find_package(yaml-cpp REQUIRED)
add_library(mhslam_eval
  align.cpp
  associate.cpp
  gt_map.cpp
  map_view.cpp
  match_truth.cpp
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
# Map renders (map_view.cpp): offscreen OpenGL through OSMesa alone (no GLU, no libGL,
# whose symbols would compete with OSMesa's).
find_library(OSMESA_LIBRARY OSMesa REQUIRED)
find_path(OSMESA_INCLUDE_DIR GL/osmesa.h REQUIRED)
target_include_directories(mhslam_eval SYSTEM PRIVATE ${OSMESA_INCLUDE_DIR})
target_link_libraries(mhslam_eval PRIVATE ${OSMESA_LIBRARY} opencv_imgcodecs opencv_imgproc)
