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

# A hash of the sources that make a sequence's images, trajectory and scan (synth/ and
# core/) and of the compiler and build type: part of a render's reuse key, so a cached
# sequence (scripts/test.sh keeps them outside the checkout) is never reused by a
# renderer that would draw it differently.
file(GLOB fingerprint_sources CONFIGURE_DEPENDS
     ${PROJECT_SOURCE_DIR}/synth/*.cpp ${PROJECT_SOURCE_DIR}/synth/*.h
     ${PROJECT_SOURCE_DIR}/core/*.cpp ${PROJECT_SOURCE_DIR}/core/*.h)
list(SORT fingerprint_sources)
string(REPLACE ";" "\n" fingerprint_list "${fingerprint_sources}")
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/fingerprint_sources.txt CONTENT "${fingerprint_list}\n")
set(fingerprint_header ${CMAKE_CURRENT_BINARY_DIR}/generated/synth/source_fingerprint.h)
set(fingerprint_stamp ${CMAKE_CURRENT_BINARY_DIR}/source_fingerprint.stamp)
add_custom_command(
  OUTPUT ${fingerprint_stamp}
  BYPRODUCTS ${fingerprint_header}
  COMMAND ${CMAKE_COMMAND} -DLIST_FILE=${CMAKE_CURRENT_BINARY_DIR}/fingerprint_sources.txt
          -DOUTPUT=${fingerprint_header} -DNAME=MHSLAM_RENDERER_SOURCES
          "-DEXTRA=${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION} ${CMAKE_BUILD_TYPE} sanitize=${MHSLAM_SANITIZE}"
          -P ${PROJECT_SOURCE_DIR}/cmake/source_fingerprint.cmake
  COMMAND ${CMAKE_COMMAND} -E touch ${fingerprint_stamp}
  DEPENDS ${fingerprint_sources} ${PROJECT_SOURCE_DIR}/cmake/source_fingerprint.cmake
          ${CMAKE_CURRENT_BINARY_DIR}/fingerprint_sources.txt
  COMMENT "Hashing the renderer's sources"
  VERBATIM)
target_sources(mhslam_synth PRIVATE ${fingerprint_stamp} ${fingerprint_header})
target_include_directories(mhslam_synth PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(mhslam_synth
  PUBLIC mhslam_core opencv_core
  PRIVATE embree yaml-cpp opencv_imgproc opencv_imgcodecs opencv_calib3d opencv_aruco nlohmann_json::nlohmann_json
          Threads::Threads mhslam_warnings)
# PCL's imported targets; only lidar_pcd.cpp includes its (slow) headers.
target_link_libraries(mhslam_synth PRIVATE ${PCL_LIBRARIES})
target_link_libraries(mhslam_synth PRIVATE mhslam_rosbag)
