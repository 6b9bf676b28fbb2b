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
