find_package(embree 3 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d aruco)
# PCL's config pulls VTK, whose VTK::mpi target needs MPI's C target (C is enabled).
find_package(MPI COMPONENTS C)
find_package(PCL 1.10 REQUIRED COMPONENTS common io)

add_library(mhslam_synth
  bag_writer.cpp
  lidar.cpp
  lidar_pcd.cpp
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
# PCL's imported targets; only lidar_pcd.cpp includes its (slow) headers.
target_link_libraries(mhslam_synth PRIVATE ${PCL_LIBRARIES})
target_link_libraries(mhslam_synth PRIVATE mhslam_rosbag)
