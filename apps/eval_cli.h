// `mhslam eval ...` subcommands (trajectory metrics). Thin: parsing and printing only.
#pragma once

#include <CLI/CLI.hpp>

namespace mhslam::apps {

void AddEvalCommands(CLI::App& app);

}  // namespace mhslam::apps
