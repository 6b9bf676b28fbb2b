#pragma once

#include <CLI/CLI.hpp>

namespace mhslam::apps {

// mhslam suite --profile ci -o DIR; mhslam suite --merge DIR... -o OUT; mhslam suite job ...
void AddSuiteCommand(CLI::App& app);

// Thrown by a command whose outcome is an exit status other than 0, 1, 2 (a failed
// regression gate: 3); main() returns `code`.
struct ExitStatus {
  int code;
};

}  // namespace mhslam::apps
