find_package(yaml-cpp REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d features2d aruco)

add_library(mhslam_slam
  bag_source.cpp
  marker_detector.cpp
  orb_extractor.cpp
  room_dictionary.cpp
  sequence.cpp)
add_library(mhslam::slam ALIAS mhslam_slam)
target_link_libraries(mhslam_slam
  PUBLIC mhslam_core opencv_core
  PRIVATE yaml-cpp opencv_imgproc opencv_imgcodecs opencv_calib3d opencv_features2d opencv_aruco mhslam_warnings)
target_link_libraries(mhslam_slam PRIVATE mhslam_rosbag)
