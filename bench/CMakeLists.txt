# Benchmarks (Google Benchmark). Not run by CTest: run them by hand, e.g.
#   build/bench/ate_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
add_executable(ate_bench ate_bench.cpp)
target_link_libraries(ate_bench PRIVATE mhslam_core mhslam_eval benchmark::benchmark Threads::Threads mhslam_warnings)

add_executable(render_bench render_bench.cpp)
target_link_libraries(render_bench PRIVATE mhslam_synth opencv_imgcodecs opencv_imgproc benchmark::benchmark mhslam_warnings)
target_compile_definitions(render_bench PRIVATE MHSLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(planes_bench planes_bench.cpp)
target_link_libraries(planes_bench PRIVATE mhslam_eval mhslam_synth benchmark::benchmark mhslam_warnings)
target_compile_definitions(planes_bench PRIVATE MHSLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(frontend_bench frontend_bench.cpp)
target_link_libraries(frontend_bench PRIVATE mhslam_slam mhslam_synth opencv_imgproc benchmark::benchmark mhslam_warnings)
target_compile_definitions(frontend_bench PRIVATE MHSLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(slam_bench slam_bench.cpp)
target_link_libraries(slam_bench PRIVATE mhslam_slam benchmark::benchmark mhslam_warnings)

add_executable(view_bench view_bench.cpp)
target_link_libraries(view_bench PRIVATE mhslam_eval benchmark::benchmark mhslam_warnings)
