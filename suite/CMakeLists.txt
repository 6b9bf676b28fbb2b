# The regression suite: jobs (render, run, evaluate as child processes of mhslam) and
# the tables, plots and gates over them. Depends on eval (in-process evaluation), not on
# slam or synth: those run as `mhslam render` / `mhslam run`.
add_library(mhslam_suite
  merge.cpp
  process.cpp
  profile.cpp
  suite.cpp)
add_library(mhslam::suite ALIAS mhslam_suite)
target_link_libraries(mhslam_suite
  PUBLIC mhslam_core
  PRIVATE mhslam_eval nlohmann_json::nlohmann_json mhslam_warnings)
