cmake_minimum_required(VERSION 3.18)
# C is enabled on purpose: PCL's config pulls VTK, whose VTK::mpi target needs MPI::MPI_C.
project(mhslam VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(MHSLAM_BUILD_TESTS "Build the GoogleTest suite" ON)
option(MHSLAM_BUILD_BENCH "Build the Google Benchmark suite" ON)
option(MHSLAM_WERROR "Treat warnings as errors" OFF)
option(MHSLAM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MHSLAM_FUZZ "Build the libFuzzer targets (clang; implies the sanitizers; scripts/fuzz.sh)" OFF)

# Data that no one on this project made (evo/TUM trajectories, real bags, scans),
# read in place, never copied into the repository.
set(MHSLAM_TESTDATA_DIR "${PROJECT_SOURCE_DIR}/../shared/testdata"
    CACHE PATH "Folder of the shared reference test data")
get_filename_component(MHSLAM_TESTDATA_DIR "${MHSLAM_TESTDATA_DIR}" ABSOLUTE)

# Warnings for our targets only (third-party headers are SYSTEM through imported targets).
add_library(mhslam_warnings INTERFACE)
target_compile_options(mhslam_warnings INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wshadow=local -Wnon-virtual-dtor
>
  $<$<AND:$<COMPILE_LANGUAGE:CXX>,$<BOOL:${MHSLAM_WERROR}>>:-Werror>)
if(MHSLAM_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "MHSLAM_FUZZ needs clang (CXX=clang++); scripts/fuzz.sh sets it")
  endif()
  set(MHSLAM_SANITIZE ON)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
if(MHSLAM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  # Under ASan, Eigen stops trusting glibc's 16-byte malloc alignment and switches to
  # its own aligned allocator, while the (uninstrumented) PCL libraries keep plain
  # malloc: clouds allocated in PCL are then freed the wrong way. ASan's malloc is
  # 16-byte aligned too, so keep Eigen's normal allocation.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()

# CMake helpers of the ROS packages (rosbag_storage) run Python with ament_package;
# only Debian's python3 has it (a pyenv python3 may come first on PATH).
if(NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python for the ROS CMake helpers")
endif()

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core)
find_package(nlohmann_json 3 REQUIRED)
find_package(Ceres REQUIRED)
find_package(CLI11 REQUIRED)

# ROS1 bags without a ROS install (catkin-style config: variables, not targets), as one
# interface target with the libraries its config leaves implicit. synth writes bags,
# slam reads them.
find_package(rosbag_storage REQUIRED)
find_package(sensor_msgs REQUIRED)
add_library(mhslam_rosbag INTERFACE)
target_include_directories(mhslam_rosbag SYSTEM INTERFACE ${rosbag_storage_INCLUDE_DIRS} ${sensor_msgs_INCLUDE_DIRS})
target_link_libraries(mhslam_rosbag INTERFACE ${rosbag_storage_LIBRARIES} rostime roscpp_serialization cpp_common)

add_subdirectory(core)
add_subdirectory(eval)
add_subdirectory(synth)
add_subdirectory(slam)
add_subdirectory(suite)
add_subdirectory(apps)

add_subdirectory(fuzz)
if(MHSLAM_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(MHSLAM_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
