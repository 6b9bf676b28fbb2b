add_executable(mhslam
  bag_cli.cpp
  main.cpp
  eval_cli.cpp
  render_cli.cpp
  run_cli.cpp)
target_link_libraries(mhslam PRIVATE mhslam_core mhslam_eval mhslam_synth mhslam_slam CLI11::CLI11 Threads::Threads mhslam_warnings)
