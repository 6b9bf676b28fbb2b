#pragma once

#include <CLI/CLI.hpp>

namespace mhslam::apps {

// mhslam view OUT -o map.png [--seq SEQ | --reference-cloud F --ground-truth F]
void AddViewCommand(CLI::App& app);

}  // namespace mhslam::apps
