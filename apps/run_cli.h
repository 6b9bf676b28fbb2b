#pragma once

#include <CLI/CLI.hpp>

namespace mhslam::apps {

// mhslam run SEQ --mode baseline|semantic -o OUT
void AddRunCommand(CLI::App& app);

}  // namespace mhslam::apps
