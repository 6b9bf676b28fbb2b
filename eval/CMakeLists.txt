add_library(mhslam_eval
  align.cpp
  associate.cpp
  pose_error.cpp
  report.cpp
  statistics.cpp)
add_library(mhslam::eval ALIAS mhslam_eval)
target_link_libraries(mhslam_eval
  PUBLIC mhslam_core
  PRIVATE nlohmann_json::nlohmann_json mhslam_warnings)
