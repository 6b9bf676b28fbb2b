// Scene files (scenes/*.yaml) onto the Scene structs. Every key is checked: an
// unknown key is an error naming the nearest valid one; every error names the file,
// the line and column (yaml-cpp marks) and the key path (e.g. spaces[2].doors[0].width).
// The annotated example is README.md's "Scene files" section.
#pragma once

#include <string>

#include "synth/scene.h"

namespace mhslam::synth {

// Parses and validates (Scene::Check, trajectory in free space). `name` is used in
// messages.
Scene ParseScene(const std::string& text, const std::string& name);
Scene LoadScene(const std::string& path);

// The built-in materials every scene may use by name (a scene may redefine them):
// plaster, posters, door, brick, wood, noise, ceiling, floor.
std::vector<Material> DefaultMaterials();

}  // namespace mhslam::synth
