// `mhslam render SCENE -o DIR`. Thin: flags onto RenderSequenceOptions.
#pragma once

#include <CLI/CLI.hpp>

namespace mhslam::apps {

void AddRenderCommand(CLI::App& app);

}  // namespace mhslam::apps
