// Test helper for tests that need a rendered sequence folder on disk.
#pragma once

#include <string>

#include "tests/testing.h"

namespace mhslam::testing {

// Renders `frames` frames (1 spp, quiet) of scenes/marker_wall_small.yaml into
// tmp/seq, with sequence.bag when `bag`; returns the folder.
std::string RenderSmallSequence(const TempDir& tmp, int frames, bool bag = false, const std::string& bag_compression = "none");

// A poster corridor with three markers walked east, back west (turning on the spot at
// each end) and east again: the second eastward walk revisits the first's views.
extern const char* const kRevisitCorridorScene;

}  // namespace mhslam::testing
