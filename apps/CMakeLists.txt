add_executable(mhslam
  bag_cli.cpp
  main.cpp
  eval_cli.cpp
  render_cli.cpp
  run_cli.cpp
  suite_cli.cpp
  view_cli.cpp)
target_link_libraries(mhslam PRIVATE mhslam_core mhslam_eval mhslam_synth mhslam_slam mhslam_suite CLI11::CLI11 Threads::Threads mhslam_warnings)
# The checkout, for the scripts the suite runs (scripts/plot.py) and its profiles; on the
# one file that needs it, so a checkout elsewhere recompiles only that one.
set_source_files_properties(suite_cli.cpp PROPERTIES COMPILE_DEFINITIONS "MHSLAM_SOURCE_DIR=\"${PROJECT_SOURCE_DIR}\"")
