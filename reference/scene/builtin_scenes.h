// @brief The built-in scenes: procedural volumes and the scene JSON around them, so volshadow
// renders the paper's kinds of data with no download.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "volume/volume.h"

namespace vs {

struct BuiltinSceneInfo {
  std::string name, description;
};
const std::vector<BuiltinSceneInfo>& builtinScenes();
// The scene document of `builtin:<name>`; throws InputError for an unknown name.
nlohmann::json builtinSceneJson(const std::string& name);

const std::vector<std::string>& builtinVolumeNames();
bool isBuiltinVolume(const std::string& name);
// Generates the named volume (float32 intensities in [0,1], spacing 1). Deterministic and
// independent of the thread count: every voxel is a pure function of its index.
RawGrid generateBuiltinVolume(const std::string& name);

}  // namespace vs
