add_executable(mhslam
  main.cpp
  eval_cli.cpp
  render_cli.cpp)
target_link_libraries(mhslam PRIVATE mhslam_core mhslam_eval mhslam_synth CLI11::CLI11 Threads::Threads mhslam_warnings)
