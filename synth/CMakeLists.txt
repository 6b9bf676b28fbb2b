find_package(embree 3 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d aruco)

add_library(mhslam_synth
  motion.cpp
  sequence_writer.cpp
  renderer.cpp
  scene.cpp
  scene_io.cpp
  texture.cpp)
add_library(mhslam::synth ALIAS mhslam_synth)
target_link_libraries(mhslam_synth
  PUBLIC mhslam_core opencv_core
  PRIVATE embree yaml-cpp opencv_imgproc opencv_imgcodecs opencv_calib3d opencv_aruco nlohmann_json::nlohmann_json
          Threads::Threads mhslam_warnings)
