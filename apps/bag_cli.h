// `mhslam bag info BAG`. Thin: printing only.
#pragma once

#include <CLI/CLI.hpp>

namespace mhslam::apps {

void AddBagCommands(CLI::App& app);

}  // namespace mhslam::apps
